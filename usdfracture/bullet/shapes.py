"""PyBullet collision shapes and frames, shared by the loader and the cluster model: hulls eroded by
the collision margin, compounds of convex hulls, round primitives, continuous collision detection,
and the pose of a body carried by another. Metres; quaternions (w, x, y, z) except at PyBullet calls.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

from ..geometry import rotations
from .quiet import pybullet

#: PyBullet's capsules and cylinders run along their local Z: the rotation (wxyz) taking Z to X / Y / Z
_TO_AXIS = {0: np.array([0.7071067811865476, 0, 0.7071067811865476, 0]),
            1: np.array([0.7071067811865476, -0.7071067811865476, 0, 0]), 2: np.array([1.0, 0, 0, 0])}


@dataclass
class BodyShape:
    """One body's collision shape as built: PyBullet shape id; margin (m) PyBullet keeps outside it;
    hulls (list of (k, 3), base frame, eroded) or None when round primitives are among the parts;
    depth (m) of the base frame's origin inside the (first) eroded hull; compound: several hulls in
    one shape (such bodies must be multibody bases, see ``build_shape``); parts: colliders in it."""

    shape_id: int
    margin: float
    hulls: list | None
    depth: float
    compound: bool
    parts: int


def erode_hulls(hulls: list, margin: float):
    """The hulls of each (k, 3) point set eroded by one common margin: ``margin``, or less where a
    hull is thinner than 4 margins (a quarter of its depth). Returns (vertices per hull, margin,
    depth of the origin in each eroded hull (m, <= 0 outside)). One margin for all: PyBullet has one
    margin per body, and a hull eroded by less than it would start interpenetrating its neighbours."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    prepared = []
    m = margin
    for points in hulls:
        try:
            hull = ConvexHull(points)
        except Exception:  # flat or degenerate: nothing to erode
            return [np.asarray(p) for p in hulls], 0.0, np.zeros(len(hulls))
        centre = points[hull.vertices].mean(axis=0)
        depth = -(hull.equations[:, :3] @ centre + hull.equations[:, 3])  # the centre's depth in each face
        m = min(m, 0.25 * float(depth.min()))
        prepared.append((points, hull, centre))
    m = max(m, 0.0)
    out = []
    for points, hull, centre in prepared:
        if m == 0.0:
            out.append(points[hull.vertices])
            continue
        eq = hull.equations.copy()
        eq[:, 3] += m
        try:
            out.append(HalfspaceIntersection(eq, centre).intersections)
        except Exception:  # a degenerate hull: keep them all as they are, with no margin shrink
            return [p[h.vertices] for p, h, _ in prepared], 0.0, np.zeros(len(hulls))
    return out, m, np.array([-float(h.equations[:, 3].max()) - m for _, h, _ in prepared])


def offset_hull(points: np.ndarray, distance: float, equations: np.ndarray | None = None) -> np.ndarray:
    """Vertices of the hull of points (k, 3) with every face moved outward by ``distance`` (m; negative
    moves them in). equations: the hull's face planes (f, 4), scipy ``ConvexHull.equations``, when
    known already."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    if distance == 0:
        return points
    if equations is None:
        hull = ConvexHull(points)
        equations, points = hull.equations, points[hull.vertices]
    eq = equations.copy()
    eq[:, 3] -= distance
    return HalfspaceIntersection(eq, points.mean(axis=0)).intersections


def hull_compound(pb, hulls, client):
    """One PyBullet collision shape of several convex hulls ((k, 3) each, metres): PyBullet reads
    each object of an OBJ file as one hull of a compound. It takes the hull of the points each
    object's faces use, so a fan over the points (every point in some face) is all it needs: no
    hull is computed here."""
    lines, base = [], 1
    for k, h in enumerate(hulls):
        n = len(h)
        lines.append(f"o hull{k}")
        # plain Python numbers: formatting numpy scalars costs an order of magnitude more
        lines += ["v %.17g %.17g %.17g" % tuple(v) for v in np.asarray(h, float).tolist()]
        lines += ["f %d %d %d" % (base, base + j, base + j + 1) for j in range(1, n - 1)]
        base += n
    with tempfile.TemporaryDirectory(prefix="usdfracture-") as folder:
        path = os.path.join(folder, "hulls.obj")
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")
        return pb.createCollisionShape(pb.GEOM_MESH, fileName=path, physicsClientId=client)


def build_shape(colliders: list, to_base, margin: float, client: int, warn=None) -> BodyShape:
    """One PyBullet collision shape for a body's ``colliders.Collider`` list.

    to_base: (rotation (3, 3), origin (3,), scale) taking the body prim's frame (stage units) to
    its base frame (metres): x_base = rotation.T @ (x - origin) * scale. Hulls are eroded by the
    margin (PyBullet adds it outside), so their surfaces stay where the stage put them; several
    hulls become a compound; hulls mixed with round primitives become one hull around all of them.
    """
    pb = pybullet()
    rot, origin, scale = to_base

    def base(points):
        return (points - origin) @ rot * scale

    hulls = [base(h) for c in colliders if c.kind == "hull" for h in c.hulls]
    rounds = [c for c in colliders if c.kind != "hull"]
    if hulls and rounds:
        if warn is not None:
            warn(f"{colliders[0].path}: {len(colliders)} colliders with a mesh among them simulated as one convex hull")
        hulls = [np.vstack(hulls + [base(c.position[None]) for c in rounds])]
        rounds = []
    if hulls:
        eroded, used, depths = erode_hulls(hulls, margin)
        if len(eroded) == 1:
            shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=eroded[0].tolist(), physicsClientId=client)
        else:
            shape = hull_compound(pb, eroded, client)
        return BodyShape(shape, used, eroded, float(depths[0]), len(eroded) > 1, len(eroded))
    kinds = {"sphere": pb.GEOM_SPHERE, "capsule": pb.GEOM_CAPSULE, "cylinder": pb.GEOM_CYLINDER}
    args = dict(shapeTypes=[], radii=[], lengths=[], collisionFramePositions=[], collisionFrameOrientations=[])
    for c in rounds:
        args["shapeTypes"].append(kinds[c.kind])
        args["radii"].append(c.radius * scale)
        args["lengths"].append(2 * c.half_height * scale)
        args["collisionFramePositions"].append(base(c.position[None])[0].tolist())
        frame = rot.T @ rotations.matrix(c.rotation) @ rotations.matrix(_TO_AXIS[c.axis])
        args["collisionFrameOrientations"].append(rotations.to_xyzw(rotations.quaternion(frame)).tolist())
    if len(rounds) == 1:
        t = args["shapeTypes"][0]
        frame = dict(collisionFramePosition=args["collisionFramePositions"][0],
                     collisionFrameOrientation=args["collisionFrameOrientations"][0], physicsClientId=client)
        if t == pb.GEOM_SPHERE:
            shape = pb.createCollisionShape(t, radius=args["radii"][0], **frame)
        else:
            shape = pb.createCollisionShape(t, radius=args["radii"][0], height=args["lengths"][0], **frame)
    else:
        shape = pb.createCollisionShapeArray(physicsClientId=client, **args)
    return BodyShape(shape, margin, None, 0.0, False, len(rounds))


def set_ccd(pb, body_id: int, radius: float, client: int) -> None:
    """Continuous collision detection for a one-hull body: a swept sphere of ``radius`` (m; half its
    centre of mass's depth in the hull, ``Body.ccd_radius``; 0: none). A thin shard moves more than
    its thickness in a step at a few m/s (5 mm at 240 Hz: 1.2 m/s) and would pass through thin
    things; Bullet sweeps it only once it moves more than half the radius in a step. (PyBullet has
    no CCD for multibody bodies: compounds and jointed bodies go without, measured.)"""
    if radius > 0:
        pb.changeDynamics(body_id, -1, ccdSweptSphereRadius=radius, physicsClientId=client)


def body_pose(client: int, body_id: int):
    """World pose of a PyBullet body's base frame: (position (3,) m, rotation matrix (3, 3))."""
    pb = pybullet()
    pos, orn = pb.getBasePositionAndOrientation(body_id, physicsClientId=client)
    return np.asarray(pos), rotations.matrix(rotations.from_xyzw(orn))


def carried_pose(client: int, body_id: int, offset):
    """World pose (position (3,) m, rotation matrix (3, 3)) of a frame at ``offset`` (position (3,),
    rotation (3, 3), or None: the body's own base frame) in PyBullet body ``body_id``'s base frame."""
    pos, rot = body_pose(client, body_id)
    if offset is None:
        return pos, rot
    return pos + rot @ offset[0], rot @ offset[1]
