"""Colliders of a rigid body as OpenUSD's physics parser describes them, in the body prim's frame.

Each collider becomes a ``Collider``: convex point sets (a Mesh's hull, its convex decomposition, a
Cube's corners) or a round primitive (sphere, capsule, cylinder) with its frame, plus its own mass
integrals (volume, centre, inertia at unit density) for ``UsdPhysics.RigidBodyAPI.
ComputeMassProperties``, computed only when the stage leaves them to the engine. Stage units
throughout; quaternions (w, x, y, z).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import rotations

HULL_APPROXIMATIONS = ("convexHull", "convexDecomposition", "boundingCube", "boundingSphere")
ROUND_KINDS = {"SphereShape": "sphere", "CapsuleShape": "capsule", "CylinderShape": "cylinder"}
AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


@dataclass
class Collider:
    """One collider, in its body prim's frame (stage units).

    path: the collider prim; kind: "hull" (``hulls`` holds its convex pieces, each (k, 3)) or
    "sphere" / "capsule" / "cylinder" (``position`` (3,), ``rotation`` (4,) wxyz, ``radius``,
    ``half_height``, ``axis`` 0/1/2 the primitive's long axis in its own frame);
    material: the bound physics material's path, or None.
    """

    path: str
    kind: str
    hulls: list = field(default_factory=list)
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    radius: float = 0.0
    half_height: float = 0.0
    axis: int = 2
    material: str | None = None
    _mass: object = field(default=None, repr=False)  # () -> (volume, centre (3,), inertia (3, 3))

    def mass_integrals(self):
        """(volume, centre of mass (3,), inertia (3, 3) about it at unit density), stage units."""
        return self._mass()


def body_colliders(stage, shapes: list, warn) -> list:
    """The ``Collider`` list of one body from the parser's ``(kind, path, desc)`` shapes; shapes the
    loader cannot simulate are reported through ``warn`` and left out."""
    out = []
    for kind, path, desc in shapes:
        material = next((str(m) for m in desc.materials), None)
        if kind == "MeshShape":
            if desc.approximation not in HULL_APPROXIMATIONS:
                warn(f"{path}: approximation {desc.approximation!r} simulated as its convex hull")
            points = _mesh_points(stage, path, desc)
            if desc.approximation == "convexDecomposition":
                hulls = _decomposition(stage, path, desc)
                out.append(Collider(path, "hull", hulls, material=material,
                                    _mass=lambda pts=points, p=path: _mesh_mass(stage, p, pts)))
            else:
                out.append(Collider(path, "hull", [points], material=material,
                                    _mass=lambda pts=points: convex_mass(pts)))
        elif kind == "CubeShape":
            corners = _cube_corners(desc)
            out.append(Collider(path, "hull", [corners], material=material,
                                _mass=lambda pts=corners: convex_mass(pts)))
        elif kind in ROUND_KINDS:
            c = Collider(path, ROUND_KINDS[kind], position=np.array(desc.localPos, float),
                         rotation=rotations.from_gf(desc.localRot), radius=float(desc.radius),
                         half_height=float(getattr(desc, "halfHeight", 0.0)),
                         axis=AXIS_INDEX[str(getattr(desc, "axis", "Z")).split(".")[-1]], material=material)
            c._mass = lambda c=c: round_mass(c)
            out.append(c)
        else:
            warn(f"{path}: {kind} colliders are not supported; ignored")
    return out


def _local_frame(desc):
    """(rotation (3, 3), translation (3,)) of a collider in its body's frame."""
    return rotations.matrix(rotations.from_gf(desc.localRot)), np.array(desc.localPos, float)


def _to_body(points: np.ndarray, desc) -> np.ndarray:
    r, t = _local_frame(desc)
    scale = np.array(getattr(desc, "meshScale", (1.0, 1.0, 1.0)), float)
    if np.any(scale != 1.0):
        points = points * scale
    if r is not rotations.IDENTITY:
        points = points @ r.T
    return points + t if t.any() else points


def _mesh_points(stage, path, desc) -> np.ndarray:
    from pxr import UsdGeom

    pts = np.array(UsdGeom.Mesh(stage.GetPrimAtPath(path)).GetPointsAttr().Get(), float).reshape(-1, 3)
    return _to_body(pts, desc)


def _cube_corners(desc) -> np.ndarray:
    h = np.array(desc.halfExtents, float)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * h
    r, t = _local_frame(desc)
    return corners @ r.T + t


def _decomposition(stage, path, desc) -> list:
    """The convex pieces (list of (k, 3), body frame) of a convexDecomposition collider: the ones the
    stage carries (usdfracture's ``UsdFractureHullsAPI``), else our own decomposition of the mesh."""
    from pxr import UsdGeom

    prim = stage.GetPrimAtPath(path)
    points_attr = prim.GetAttribute("usdfracture:hulls:points")
    counts_attr = prim.GetAttribute("usdfracture:hulls:counts")
    pieces = None
    if points_attr and counts_attr and points_attr.HasAuthoredValue() and counts_attr.HasAuthoredValue():
        pts = np.array(points_attr.Get(), float).reshape(-1, 3)
        counts = np.array(counts_attr.Get(), int)
        if counts.sum() == len(pts) and np.all(counts >= 4):
            pieces = np.split(pts, np.cumsum(counts)[:-1])
    if pieces is None:
        from ..geometry.collision import convex_pieces
        from ..geometry.polygons import fan_triangles_of_counts

        mesh = UsdGeom.Mesh(prim)
        tris, _ = fan_triangles_of_counts(mesh.GetFaceVertexCountsAttr().Get(), mesh.GetFaceVertexIndicesAttr().Get())
        pieces = convex_pieces(np.array(mesh.GetPointsAttr().Get(), float), tris)
    return [_to_body(p, desc) for p in pieces]


def _mesh_mass(stage, path, points):
    """Mass integrals of a closed Mesh collider's own polyhedron (points (k, 3) in the body frame)."""
    from pxr import UsdGeom

    from ..geometry.mass import polyhedra_mass_properties
    from ..geometry.polygons import fan_triangles_of_counts

    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(path))
    tris, _ = fan_triangles_of_counts(mesh.GetFaceVertexCountsAttr().Get(), mesh.GetFaceVertexIndicesAttr().Get())
    vol, com, inertia = polyhedra_mass_properties(points, tris, np.zeros(len(tris), int), 1, points.mean(0)[None])
    if vol[0] < 0:  # wound inward: the same body, every integral negated
        return -float(vol[0]), com[0], -inertia[0]
    return float(vol[0]), com[0], inertia[0]


def convex_mass(points: np.ndarray):
    """Mass integrals (volume, centre (3,), inertia (3, 3) unit density) of the hull of points (k, 3)."""
    from scipy.spatial import ConvexHull

    from ..geometry.mass import polyhedra_mass_properties
    from ..geometry.polygons import cross, dot

    hull = ConvexHull(points)
    tris = hull.simplices.copy()
    centre = points[hull.vertices].mean(axis=0)
    normals = cross(points[tris[:, 1]] - points[tris[:, 0]], points[tris[:, 2]] - points[tris[:, 0]])
    flip = dot(normals, points[tris[:, 0]] - centre) < 0
    tris[flip] = tris[flip][:, ::-1]
    vol, com, inertia = polyhedra_mass_properties(points, tris, np.zeros(len(tris), int), 1, centre[None])
    return float(vol[0]), com[0], inertia[0]


def round_mass(c: Collider):
    """Mass integrals of a sphere, cylinder or capsule collider (closed forms)."""
    rad, half = c.radius, c.half_height
    if c.kind == "sphere":
        v = 4.0 / 3.0 * math.pi * rad**3
        return v, c.position, np.eye(3) * 0.4 * rad**2 * v
    if c.kind == "cylinder":
        v = math.pi * rad**2 * 2 * half
        along = 0.5 * rad**2 * v
        across = v * (3 * rad**2 + (2 * half) ** 2) / 12.0
    else:  # capsule: a cylinder plus two half spheres
        vc = math.pi * rad**2 * 2 * half
        vs = 4.0 / 3.0 * math.pi * rad**3
        v = vc + vs
        along = 0.5 * rad**2 * vc + 0.4 * rad**2 * vs
        across = vc * (3 * rad**2 + (2 * half) ** 2) / 12.0 + vs * (0.4 * rad**2 + half**2 + 0.75 * half * rad)
    inertia = np.eye(3) * across
    inertia[c.axis, c.axis] = along
    r = rotations.matrix(c.rotation)
    return v, c.position, r @ inertia @ r.T
