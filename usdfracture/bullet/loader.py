"""A general UsdPhysics -> PyBullet loader, driven by what OpenUSD's physics parser reads.

Everything is converted to SI inside PyBullet (metres, kilograms, seconds) and back to stage units
outside. Each rigid body becomes one PyBullet body whose base frame is its centre of mass with the
principal axes, so the inertia is exactly the stage's (``changeDynamics(localInertiaDiagonal=...)``)
and not PyBullet's bounding-box guess for hulls. Convex hulls are shrunk inward by the collision
margin, which PyBullet adds outside every hull: touching shards then start exactly touching instead
of 2 margins interpenetrated. A ``convexDecomposition`` collider becomes a compound of convex hulls:
the ones the stage carries (usdfracture's ``FractureHullsAPI``), else our own decomposition of the
mesh (``usdfracture.collision``); PyBullet builds a compound from an OBJ file with one object per
hull, the only way it takes several hulls in one shape. Fixed joints are simulated as intact pieces
(``cluster``, the default) or as PyBullet constraints (``joints``).
"""
from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass

import numpy as np

from .quiet import pybullet

from .cluster import Bond, Clusters
from .joints import Glue, break_limits, fixed_joints, jointed_bodies, load_fixed_joints
from .parse import JOINT_KINDS, parse_stage
from .shapes import carried_pose, hull_compound, quat_xyzw, set_ccd

DEFAULT_MARGIN_M = 0.001  # PyBullet's default collision margin
DEFAULT_FRICTION = 0.5  # PyBullet's default lateral friction, used where no material is bound


class LoaderWarning(UserWarning):
    """Something in the stage the loader cannot model faithfully (it says which prims)."""


@dataclass
class Body:
    """One rigid body as loaded: prim path, PyBullet id and the frame bookkeeping (SI units).

    com_local: (3,) centre of mass in the prim's frame (m); principal: (4,) xyzw rotation of the
    principal axes in the prim's frame; mass (kg); inertia: (3,) principal moments (kg m^2).
    """

    path: str
    body_id: int
    mass: float
    inertia: np.ndarray
    com_local: np.ndarray
    principal: np.ndarray
    dynamic: bool
    half_size: float = 0.0
    bounds: np.ndarray | None = None  # (2, 3) world bounds of the colliders at load time (m)
    shapes: int = 1  # collision shapes in the body (convex pieces of a compound, primitives)
    hulls: list | None = None  # (k, 3) convex hulls in the base frame (m, shrunk); None: primitives too
    margin: float = DEFAULT_MARGIN_M  # the collision margin the body was given (m)
    friction: float = DEFAULT_FRICTION
    restitution: float = 0.0
    ccd_radius: float = 0.0  # swept-sphere radius for continuous collision detection (m; 0: none)
    # (position (3,), rotation (3, 3)) of this body's base frame in the PyBullet body that carries it
    # when it is part of an intact piece (cluster model), else None: body_id is its own body
    offset: tuple | None = None


@dataclass
class Scene:
    """The loaded stage: bodies by prim path and by PyBullet id, and the unit conversion."""

    client: int
    bodies: dict
    static_ids: list
    meters_per_unit: float
    kilograms_per_unit: float
    up_axis: str
    gravity: np.ndarray  # (3,) m/s^2
    warnings: list
    owns_client: bool = False
    glue: object = None  # cluster.Clusters or joints.Glue when the stage has fixed joints

    def step(self) -> list:
        """One simulation step; fixed joints break as UsdPhysics says. Returns the joints broken."""
        if self.glue is not None:
            return self.glue.step()
        pybullet().stepSimulation(physicsClientId=self.client)
        return []

    def base_pose(self, b: Body):
        """World pose of a body's base frame (centre of mass, principal axes): (position (3,) m,
        quaternion (4,) xyzw), also when an intact piece carries it."""
        if b.offset is None:
            pos, orn = pybullet().getBasePositionAndOrientation(b.body_id, physicsClientId=self.client)
            return np.asarray(pos), np.asarray(orn)
        pos, rot = carried_pose(self.client, b.body_id, b.offset)
        return pos, quat_xyzw(rot)

    def base_velocity(self, b: Body):
        """(velocity of the centre of mass (3,) m/s, angular velocity (3,) rad/s), world frame."""
        pb = pybullet()
        v, w = (np.asarray(x) for x in pb.getBaseVelocity(b.body_id, physicsClientId=self.client))
        if b.offset is None:
            return v, w
        pos, orn = pb.getBasePositionAndOrientation(b.body_id, physicsClientId=self.client)
        rot = np.asarray(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return v + np.cross(w, rot @ b.offset[0]), w

    def apply_impulses(self, impulses: list) -> None:
        """Impulses [(Body, (3,) N s)] at bodies' centres of mass, all at once (the bonds of an
        intact piece take them first, and may break)."""
        pb = pybullet()
        for b, j in impulses:
            if b.offset is None:  # its own body
                v, w = pb.getBaseVelocity(b.body_id, physicsClientId=self.client)
                pb.resetBaseVelocity(b.body_id, (np.asarray(v) + np.asarray(j) / b.mass).tolist(), w,
                                     physicsClientId=self.client)
        held = [(b, j) for b, j in impulses if b.offset is not None]
        if held:
            self.glue.apply_impulses(held)

    @property
    def dynamic(self) -> list:
        return [b for b in self.bodies.values() if b.dynamic]

    def prim_pose(self, path: str):
        """World pose of the prim's frame: (position (3,) in stage units, quaternion (4,) wxyz)."""
        b = self.bodies[path]
        pos, orn = self.base_pose(b)
        return self._prim_from_base(b, pos, orn)

    def _prim_from_base(self, b: Body, pos, orn):
        from scipy.spatial.transform import Rotation

        r_base = Rotation.from_quat(orn)
        r_prim = r_base * Rotation.from_quat(b.principal).inv()
        p_prim = pos - r_prim.apply(b.com_local)
        q = r_prim.as_quat()
        return p_prim / self.meters_per_unit, np.array([q[3], q[0], q[1], q[2]])

    def com_positions(self) -> np.ndarray:
        """(n, 3) centres of mass of the dynamic bodies, metres, in ``dynamic`` order."""
        return np.array([self.base_pose(b)[0] for b in self.dynamic]).reshape(-1, 3)

    def disconnect(self) -> None:
        pb = pybullet()

        if self.owns_client:
            pb.disconnect(self.client)


def open_stage(stage_or_path):
    """A ``Usd.Stage`` from a stage or a path (``InputError`` for a missing or unreadable file)."""
    from ..source import open_usd

    if isinstance(stage_or_path, (str, os.PathLike)):
        return open_usd(os.fspath(stage_or_path))
    return stage_or_path


GLUE_MODELS = ("cluster", "joints", "none")


def load(stage_or_path, client=None, *, margin: float = DEFAULT_MARGIN_M, maximal_coordinates: bool = True,
         gravity=None, glue: str = "cluster") -> Scene:
    """Load every UsdPhysics rigid body and collider of a stage into PyBullet.

    client: a PyBullet client id (default: a new DIRECT client owned by the scene).
    margin: collision margin in metres; hulls are shrunk by it so the surfaces stay where the stage
        put them. gravity: (3,) m/s^2 to override the stage's PhysicsScene.
    glue: how fixed joints are simulated: "cluster" (bodies held together are one compound body
        until their joints break, ``cluster.Clusters``) or "joints" (one PyBullet constraint per
        joint, ``joints.Glue``; bodies with round colliders are always jointed), or "none" (fixed
        joints ignored: every body loose).
    Warnings (``LoaderWarning``) name the prims the loader cannot model.
    """
    pb = pybullet()
    from pxr import UsdGeom, UsdPhysics

    from ..errors import InputError

    if glue not in GLUE_MODELS:
        raise InputError(f"glue model must be one of {', '.join(GLUE_MODELS)}, got {glue!r}")
    stage = open_stage(stage_or_path)
    owns = client is None
    if owns:
        client = pb.connect(pb.DIRECT)
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    kpu = float(UsdPhysics.GetStageKilogramsPerUnit(stage))
    up = str(UsdGeom.GetStageUpAxis(stage))
    parsed = parse_stage(stage)
    notes: list[str] = []

    def warn(msg):
        notes.append(msg)
        warnings.warn(msg, LoaderWarning, stacklevel=3)

    g = _gravity(parsed, up, mpu) if gravity is None else np.asarray(gravity, float)
    pb.setGravity(*g, physicsClientId=client)
    materials = {p: d for p, d in parsed.get("RigidBodyMaterial", [])}
    for kind in JOINT_KINDS:
        if kind != "FixedJoint" and parsed.get(kind):
            paths = ", ".join(p for p, _ in parsed[kind][:5])
            warn(f"{len(parsed[kind])} {kind}(s) not simulated (only fixed joints are supported): {paths}")
    jointed = jointed_bodies(parsed)
    shapes_of: dict[str, list] = {}
    static_shapes = []
    for kind, items in parsed.items():
        if not kind.endswith("Shape"):
            continue
        for path, desc in items:
            if not desc.collisionEnabled:
                continue
            if not desc.isValid:
                warn(f"{path}: invalid collider description, skipped")
                continue
            body = str(desc.rigidBody)
            (shapes_of.setdefault(body, []) if body else static_shapes).append((kind, path, desc))

    bodies: dict[str, Body] = {}
    body_descs = {p: d for p, d in parsed.get("RigidBody", [])}
    for body_path in shapes_of:
        if body_path not in body_descs:
            warn(f"{body_path}: colliders point at a rigid body the parser did not find; skipped")
    for path, desc in parsed.get("RigidBody", []):
        if not desc.rigidBodyEnabled:
            continue
        shapes = shapes_of.get(path, [])
        if not shapes:
            warn(f"{path}: rigid body without an enabled collider, not simulated")
            continue
        # getConstraintState, which breaking needs, works only for multibody bodies
        bodies[path] = _load_body(stage, path, desc, shapes, materials, client, mpu, kpu, margin,
                                  maximal_coordinates and path not in jointed, warn)
    static_ids = [_load_static(stage, kind, path, desc, materials, client, mpu, margin, warn)
                  for kind, path, desc in static_shapes]
    held = None
    if parsed.get("FixedJoint") and glue != "none":
        held = _glue(parsed, bodies, glue, client, mpu, kpu, margin, warn)
    return Scene(client, bodies, [i for i in static_ids if i is not None], mpu, kpu, up, g, notes,
                 owns_client=owns, glue=held)


def _glue(parsed, bodies: dict, model: str, client, mpu, kpu, margin, warn):
    """The scene's fixed joints as ``Clusters`` or ``Glue`` (None when none joins two bodies)."""
    if model == "cluster":
        found = fixed_joints(parsed, bodies, warn)
        if not found:
            return None
        shards = sorted({id(b): b for _, _, b0, b1 in found for b in (b0, b1)}.values(), key=lambda b: b.path)
        if all(b.hulls is not None for b in shards):
            index = {id(b): i for i, b in enumerate(shards)}
            # the bond acts at body0's joint frame origin, in body0's base frame (m)
            axes = {id(b): _matrix(np.roll(b.principal, 1)) for b in shards}
            bonds = [Bond(path, index[id(b0)], index[id(b1)],
                          axes[id(b0)].T @ (np.array(desc.localPose0Position, float) * mpu - b0.com_local),
                          *break_limits(desc, mpu, kpu)) for path, desc, b0, b1 in found]
            return Clusters(client, shards, bonds)
        warn("jointed bodies with round colliders: fixed joints simulated as PyBullet constraints")
    said = model == "cluster"  # the skipped joints were named already
    joints = load_fixed_joints(parsed, bodies, client, mpu, kpu, (lambda _: None) if said else warn)
    if not joints:
        return None
    glue = Glue(client, joints, [b.body_id for b in bodies.values() if b.dynamic])
    glue.filter_touching({b.body_id: b.bounds for b in bodies.values()}, margin)
    return glue


def _gravity(parsed, up: str, mpu: float) -> np.ndarray:
    axis = {"X": 0, "Y": 1, "Z": 2}[up]
    default = np.zeros(3)
    default[axis] = -9.81
    scenes = parsed.get("Scene", [])
    if not scenes:
        return default
    d = scenes[0][1]
    direction = np.array(d.gravityDirection, float)
    magnitude = float(d.gravityMagnitude)
    if not np.any(direction):
        direction = default / 9.81
    if not math.isfinite(magnitude) or magnitude < 0:
        magnitude = 9.81 / mpu
    return direction / np.linalg.norm(direction) * magnitude * mpu


def _material(desc, materials):
    """(friction, restitution, density or None) of a collider's bound physics material."""
    for m in desc.materials:
        mat = materials.get(str(m))
        if mat is not None:
            return float(mat.dynamicFriction), float(mat.restitution), float(mat.density)
    return DEFAULT_FRICTION, 0.0, None


def _quat_wxyz(q) -> np.ndarray:
    """(w, x, y, z) of a Gf quaternion."""
    i = q.imaginary
    return np.array((q.real, i[0], i[1], i[2]))


_IDENTITY = np.eye(3)
_IDENTITY.setflags(write=False)


def _matrix(q_wxyz) -> np.ndarray:
    """(3, 3) column-vector rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q_wxyz
    if x == 0.0 and y == 0.0 and z == 0.0:
        return _IDENTITY
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _rot(q_wxyz):
    from scipy.spatial.transform import Rotation

    w, x, y, z = q_wxyz
    return Rotation.from_quat([x, y, z, w])


def _hull_points(stage, kind, path, desc):
    """Collider vertices (k, 3) in the body frame (stage units), or None for round primitives."""
    from pxr import UsdGeom

    r = _matrix(_quat_wxyz(desc.localRot))
    t = np.array(desc.localPos, float)
    if kind == "MeshShape":
        pts = np.array(UsdGeom.Mesh(stage.GetPrimAtPath(path)).GetPointsAttr().Get(), float)
        scale = np.array(desc.meshScale, float)
        if np.any(scale != 1.0):
            pts *= scale
        if r is not _IDENTITY:
            pts = pts @ r.T
        return pts + t if t.any() else pts
    if kind == "CubeShape":
        h = np.array(desc.halfExtents, float)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * h
        return corners @ r.T + t
    return None


def _decomposition(stage, path, desc):
    """The convex pieces (list of (k, 3) in the body frame) of a convexDecomposition collider."""
    from pxr import UsdGeom

    prim = stage.GetPrimAtPath(path)
    points_attr = prim.GetAttribute("fracture:hulls:points")
    counts_attr = prim.GetAttribute("fracture:hulls:counts")
    if points_attr and counts_attr and points_attr.HasAuthoredValue() and counts_attr.HasAuthoredValue():
        pts = np.array(points_attr.Get(), float).reshape(-1, 3)
        counts = np.array(counts_attr.Get(), int)
        if counts.sum() == len(pts) and np.all(counts >= 4):
            pieces = np.split(pts, np.cumsum(counts)[:-1])
        else:
            pieces = None
    else:
        pieces = None
    if pieces is None:  # no stored decomposition: make one from the mesh
        from ..collision import convex_pieces
        from ..polygons import fan_triangles_of_counts

        mesh = UsdGeom.Mesh(prim)
        pts = np.array(mesh.GetPointsAttr().Get(), float)
        counts = np.array(mesh.GetFaceVertexCountsAttr().Get(), int)
        tris, _ = fan_triangles_of_counts(counts, mesh.GetFaceVertexIndicesAttr().Get())
        pieces = convex_pieces(pts, tris)
    r = _matrix(_quat_wxyz(desc.localRot))
    t = np.array(desc.localPos, float)
    scale = np.array(desc.meshScale, float)
    return [(p * scale) @ r.T + t for p in pieces]


def _mesh_mass(stage, path, points):
    """(volume, com (3,), inertia (3, 3) unit density) of a closed Mesh collider's own polyhedron,
    its points (k, 3) already in the body frame."""
    from pxr import UsdGeom

    from ..mass import polyhedra_mass_properties
    from ..polygons import fan_triangles_of_counts

    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(path))
    counts = np.array(mesh.GetFaceVertexCountsAttr().Get(), int)
    tris, _ = fan_triangles_of_counts(counts, mesh.GetFaceVertexIndicesAttr().Get())
    vol, com, inertia = polyhedra_mass_properties(points, tris, np.zeros(len(tris), int), 1, points.mean(0)[None])
    if vol[0] < 0:  # wound inward: the same body, every integral negated
        return -float(vol[0]), com[0], -inertia[0]
    return float(vol[0]), com[0], inertia[0]


def _convex_mass(points):
    """(volume, com (3,), inertia (3, 3) unit density) of the convex hull of points."""
    from scipy.spatial import ConvexHull

    from ..mass import polyhedra_mass_properties

    hull = ConvexHull(points)
    tris = hull.simplices.copy()
    centre = points[hull.vertices].mean(axis=0)
    normals = np.cross(points[tris[:, 1]] - points[tris[:, 0]], points[tris[:, 2]] - points[tris[:, 0]])
    flip = np.einsum("ij,ij->i", normals, points[tris[:, 0]] - centre) < 0
    tris[flip] = tris[flip][:, ::-1]
    vol, com, inertia = polyhedra_mass_properties(points, tris, np.zeros(len(tris), int), 1, centre[None])
    return float(vol[0]), com[0], inertia[0]


def _round_mass(kind, desc):
    """(volume, com, inertia unit density, radius, half height, axis index) of round primitives."""
    t = np.array(desc.localPos, float)
    rad = float(desc.radius)
    if kind == "SphereShape":
        v = 4.0 / 3.0 * math.pi * rad**3
        return v, t, np.eye(3) * 0.4 * rad**2 * v, rad, 0.0, 2
    half = float(desc.halfHeight)
    axis = {"X": 0, "Y": 1, "Z": 2}[str(desc.axis).split(".")[-1]]
    if kind == "CylinderShape":
        v = math.pi * rad**2 * 2 * half
        along = 0.5 * rad**2 * v
        across = v * (3 * rad**2 + (2 * half) ** 2) / 12.0
        inertia = np.eye(3) * across
    else:  # capsule: cylinder plus two half spheres
        vc = math.pi * rad**2 * 2 * half
        vs = 4.0 / 3.0 * math.pi * rad**3
        v = vc + vs
        along = 0.5 * rad**2 * vc + 0.4 * rad**2 * vs
        across = vc * (3 * rad**2 + (2 * half) ** 2) / 12.0 + vs * (0.4 * rad**2 + half**2 + 0.75 * half * rad)
        inertia = np.eye(3) * across
    inertia[axis, axis] = along
    r = _rot(_quat_wxyz(desc.localRot)).as_matrix()
    return v, t, r @ inertia @ r.T, rad, half, axis


def _shrink(points: np.ndarray, margin: float):
    """Vertices of the hull of points eroded by ``margin`` (and the margin used, smaller for slivers)."""
    shrunk, m, _ = _shrink_all([points], margin)
    return shrunk[0], m


def _shrink_all(hulls: list, margin: float):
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
    if m <= 0:
        m = 0.0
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


def _load_body(stage, path, desc, shapes, materials, client, mpu, kpu, margin, maximal, warn) -> Body:
    pb = pybullet()
    from pxr import Gf, UsdPhysics

    parts = []  # (kind, data) in body frame, stage units
    infos = {}
    friction, restitution = DEFAULT_FRICTION, 0.0
    for kind, spath, sdesc in shapes:
        pts = _hull_points(stage, kind, spath, sdesc)
        if kind == "MeshShape" and sdesc.approximation not in ("convexHull", "convexDecomposition",
                                                                "boundingCube", "boundingSphere"):
            warn(f"{spath}: approximation {sdesc.approximation!r} simulated as its convex hull")
        if kind == "MeshShape" and sdesc.approximation == "convexDecomposition":
            pieces = _decomposition(stage, spath, sdesc)
            parts += [("hull", p) for p in pieces]
            infos[spath] = lambda pts=pts, spath=spath: _mesh_mass(stage, spath, pts)
        elif pts is not None:
            parts.append(("hull", pts))
            infos[spath] = lambda pts=pts: _convex_mass(pts)
        elif kind in ("SphereShape", "CapsuleShape", "CylinderShape"):
            vol, com, inertia, rad, half, axis = _round_mass(kind, sdesc)
            parts.append((kind, (np.array(sdesc.localPos, float), _quat_wxyz(sdesc.localRot), rad, half, axis)))
            infos[spath] = lambda v=(vol, com, inertia): v
        else:
            warn(f"{spath}: {kind} colliders are not supported; ignored")
            continue
        friction, restitution, _ = _material(sdesc, materials)

    def mass_info(prim):
        # called by OpenUSD only for what the stage does not author (mass, inertia, centre of mass)
        mi = UsdPhysics.RigidBodyAPI.MassInformation()
        compute = infos.get(str(prim.GetPath()))
        vol, com, inertia = compute() if compute else (0.0, np.zeros(3), np.zeros((3, 3)))
        mi.volume = vol
        mi.centerOfMass = Gf.Vec3f(*map(float, com))
        mi.inertia = Gf.Matrix3f(*map(float, inertia.reshape(-1)))
        mi.localPos = Gf.Vec3f(0, 0, 0)
        mi.localRot = Gf.Quatf(1, 0, 0, 0)
        return mi

    prim = stage.GetPrimAtPath(path)
    mass, diag, com, axes = UsdPhysics.RigidBodyAPI(prim).ComputeMassProperties(mass_info)
    dynamic = not desc.kinematicBody and mass > 0
    if desc.kinematicBody:
        warn(f"{path}: kinematic body simulated as static")
    com = np.array(com, float)
    m_principal, m_body = _matrix(_quat_wxyz(axes)), _matrix(_quat_wxyz(desc.rotation))
    p_body = np.array(desc.position, float)
    # express every collider in the principal frame (origin at the centre of mass), in metres
    types, kw = [], dict(radii=[], halfExtents=[], lengths=[], fileNames=[], meshScales=[], planeNormals=[],
                         vertices=[], collisionFramePositions=[], collisionFrameOrientations=[])
    used_margin = margin
    extent = 0.0
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for kind, data in parts:
        if kind == "hull":
            world = (data if m_body is _IDENTITY else data @ m_body.T) + p_body
            lo, hi = np.minimum(lo, world.min(0) * mpu), np.maximum(hi, world.max(0) * mpu)
            local = (data - com) @ m_principal * mpu
            extent = max(extent, float(np.abs(local).max()))
            types.append(pb.GEOM_MESH)
            kw["vertices"].append(local)
            frame_p, frame_q = [0, 0, 0], [0, 0, 0, 1]
            rad = half = 0.0
        else:
            pos, q, rad, half, axis = data
            types.append({"SphereShape": pb.GEOM_SPHERE, "CapsuleShape": pb.GEOM_CAPSULE,
                          "CylinderShape": pb.GEOM_CYLINDER}[kind])
            # PyBullet's capsules and cylinders run along their local Z axis
            to_axis = {0: [0, 0.7071067811865476, 0, 0.7071067811865476],
                       1: [-0.7071067811865476, 0, 0, 0.7071067811865476], 2: [0, 0, 0, 1]}[axis]
            frame_p = ((pos - com) @ m_principal * mpu).tolist()
            frame_q = quat_xyzw(m_principal.T @ _matrix(q) @ _matrix(np.roll(to_axis, 1))).tolist()
            kw["vertices"].append([])
            extent = max(extent, float(np.linalg.norm(frame_p)) + (rad + half) * mpu)
            centre = (m_body @ pos + p_body) * mpu
            lo, hi = np.minimum(lo, centre - (rad + half) * mpu), np.maximum(hi, centre + (rad + half) * mpu)
        kw["radii"].append(rad * mpu)
        kw["lengths"].append(2 * half * mpu)
        kw["halfExtents"].append([0, 0, 0])
        kw["fileNames"].append("")
        kw["meshScales"].append([1, 1, 1])
        kw["planeNormals"].append([0, 0, 1])
        kw["collisionFramePositions"].append(frame_p)
        kw["collisionFrameOrientations"].append(frame_q)
    hulls = [i for i, t in enumerate(types) if t == pb.GEOM_MESH]
    depths = np.zeros(1)
    if hulls:
        shrunk, used_margin, depths = _shrink_all([kw["vertices"][i] for i in hulls], margin)
        for i, v in zip(hulls, shrunk):
            kw["vertices"][i] = v.tolist()
    compound = len(types) > 1 and len(hulls) == len(types)
    if compound:
        shape = hull_compound(pb, [np.array(v) for v in kw["vertices"]], client)
    elif len(types) > 1 and hulls:
        # PyBullet cannot put hull vertices into a compound shape: one hull around all parts
        warn(f"{path}: {len(types)} colliders with a mesh among them simulated as one convex hull")
        merged = np.vstack([(d - com) @ m_principal * mpu if k == "hull" else
                            ((d[0] - com) @ m_principal * mpu)[None] for k, d in parts])
        (shrunk,), used_margin, depths = _shrink_all([merged], margin)
        types, kw = [pb.GEOM_MESH], dict(kw, vertices=[shrunk.tolist()], collisionFramePositions=[[0, 0, 0]],
                                         collisionFrameOrientations=[[0, 0, 0, 1]])
        shape = _shape(pb, types, kw, client)
    else:
        shape = _shape(pb, types, kw, client)
    base_pos = (p_body + m_body @ com) * mpu
    q_principal = quat_xyzw(m_principal)
    q_base = q_principal if m_body is _IDENTITY else quat_xyzw(m_body @ m_principal)
    body_id = pb.createMultiBody(
        baseMass=float(mass * kpu) if dynamic else 0.0, baseCollisionShapeIndex=shape,
        basePosition=base_pos.tolist(), baseOrientation=q_base.tolist(),
        # measured: a maximal-coordinate body's compound children keep PyBullet's default 1 mm
        # margin whatever changeDynamics sets (0.8 mm initial overlaps); as a multibody base they
        # take it
        useMaximalCoordinates=maximal and not compound, physicsClientId=client,
    )
    inertia_si = np.array(diag, float) * kpu * mpu**2
    # the mass goes with the inertia: with maximal coordinates PyBullet zeroes a mass left out here
    pb.changeDynamics(body_id, -1, mass=float(mass * kpu) if dynamic else 0.0,
                      localInertiaDiagonal=inertia_si.tolist() if dynamic else [0, 0, 0],
                      lateralFriction=friction, restitution=restitution, linearDamping=0.0, angularDamping=0.0,
                      collisionMargin=used_margin, physicsClientId=client)
    ccd = max(0.5 * float(depths[0]), 0.0) if dynamic and types == [pb.GEOM_MESH] else 0.0
    if maximal and not compound:  # multibody bodies are never swept
        set_ccd(pb, body_id, ccd, client)
    if dynamic:
        v = np.array(desc.linearVelocity, float) * mpu
        w = np.radians(np.array(desc.angularVelocity, float))
        if v.any() or w.any():
            pb.resetBaseVelocity(body_id, v.tolist(), w.tolist(), physicsClientId=client)
        if desc.startsAsleep:
            pb.changeDynamics(body_id, -1, activationState=pb.ACTIVATION_STATE_SLEEP, physicsClientId=client)
    q = q_principal
    hull_only = bool(types) and all(t == pb.GEOM_MESH for t in types)
    return Body(path, body_id, float(mass * kpu) if dynamic else 0.0, inertia_si, com * mpu, q, dynamic,
                half_size=extent, bounds=np.array([lo, hi]), shapes=len(types),
                hulls=[np.array(v, float) for v in kw["vertices"]] if hull_only else None, margin=used_margin,
                friction=friction, restitution=restitution, ccd_radius=ccd)


def _shape(pb, types, kw, client):
    """One PyBullet collision shape for a body's colliders (already in its principal frame)."""
    if len(types) == 1:
        t = types[0]
        frame = dict(collisionFramePosition=kw["collisionFramePositions"][0],
                     collisionFrameOrientation=kw["collisionFrameOrientations"][0], physicsClientId=client)
        if t == pb.GEOM_MESH:
            return pb.createCollisionShape(t, vertices=kw["vertices"][0], **frame)
        if t == pb.GEOM_SPHERE:
            return pb.createCollisionShape(t, radius=kw["radii"][0], **frame)
        return pb.createCollisionShape(t, radius=kw["radii"][0], height=kw["lengths"][0], **frame)
    args = {k: v for k, v in kw.items() if k != "vertices"}  # the array call takes no hull vertices
    return pb.createCollisionShapeArray(shapeTypes=types, physicsClientId=client, **args)


def _load_static(stage, kind, path, desc, materials, client, mpu, margin, warn):
    """A collider without a rigid body: a static PyBullet body at its world pose."""
    pb = pybullet()
    from pxr import Usd, UsdGeom

    friction, restitution, _ = _material(desc, materials)
    prim = stage.GetPrimAtPath(path)
    xf = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    if kind == "PlaneShape":
        axis = {"X": 0, "Y": 1, "Z": 2}[str(desc.axis).split(".")[-1]]
        normal = xf[axis, :3] / np.linalg.norm(xf[axis, :3])
        origin = xf[3, :3] * mpu
        shape = pb.createCollisionShape(pb.GEOM_PLANE, planeNormal=[0, 0, 1], physicsClientId=client)
        from scipy.spatial.transform import Rotation

        rot, _ = Rotation.align_vectors([normal], [[0, 0, 1]])
        body = pb.createMultiBody(0, shape, basePosition=origin.tolist(), baseOrientation=rot.as_quat().tolist(),
                                  physicsClientId=client)
    elif kind in ("MeshShape", "CubeShape"):
        if kind == "MeshShape":
            m = UsdGeom.Mesh(prim)
            pts = np.asarray(m.GetPointsAttr().Get(), float)
            world = (pts @ xf[:3, :3] + xf[3, :3]) * mpu
            counts = np.asarray(m.GetFaceVertexCountsAttr().Get())
            idx = np.asarray(m.GetFaceVertexIndicesAttr().Get())
            from ..polygons import fan_triangles_of_counts

            tris, _ = fan_triangles_of_counts(counts, idx)
            if desc.approximation == "none":
                shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=world.tolist(),
                                                indices=tris.reshape(-1).tolist(), physicsClientId=client)
            else:
                shrunk, _ = _shrink(world, margin)
                shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=shrunk.tolist(), physicsClientId=client)
        else:
            corners = _hull_points(stage, kind, path, desc)  # parser frame: world for static colliders
            shrunk, _ = _shrink(corners * mpu, margin)
            shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=shrunk.tolist(), physicsClientId=client)
        body = pb.createMultiBody(0, shape, physicsClientId=client)
    else:
        warn(f"{path}: static {kind} colliders are not supported; ignored")
        return None
    pb.changeDynamics(body, -1, lateralFriction=friction, restitution=restitution, physicsClientId=client)
    return body
