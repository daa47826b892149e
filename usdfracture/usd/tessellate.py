"""USD solid prims as closed triangle meshes in their own frame: Cube, Sphere, Cylinder, Cone, Capsule
(tessellated, with their exact normals) and Mesh (polygons triangulated, coincident points merged).

Primitives are made at unit size and scaled, and Mesh points are merged only where they coincide
to ``MERGE_RELATIVE`` of the mesh's size, so a 1 mm sphere is as closed as a 1 km one (trimesh's
own merge tolerance is an absolute 1e-8).
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry.solids import edge_report, repair_mesh

MERGE_RELATIVE = 1e-12  #: points of a Mesh closer than this fraction of its size are one point


def axis_rotation(axis: str) -> np.ndarray:
    """(3, 3) row-vector rotation taking the local +Z axis of the primitives to USD ``axis``."""
    return {"Z": np.eye(3), "X": np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], float),
            "Y": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)}[axis]


def tessellate(prim, resolution: int, time, repairs: list | None = None):
    """(``trianglemesh.TriangleMesh`` in prim-local coordinates, chord error, normal function or None, smooth?) of a
    solid prim, its attributes read at ``time`` (a ``Usd.TimeCode``).

    The normal function takes (points (n, 3), face normals (n, 3)) in the prim's frame and gives the
    primitive's exact outward normals there (a face normal tells a cap from a side on a rim)."""
    from ..geometry import trianglemesh

    kind = prim.GetTypeName()
    path = prim.GetPath()

    def attr(name, default):
        a = prim.GetAttribute(name)
        v = a.Get(time) if a else None
        return default if v is None else v

    if kind == "Mesh":
        return mesh_prim(prim, time, repairs)
    if kind == "Cube":
        size = float(attr("size", 2.0))
        if not np.isfinite(size) or size <= 0:
            raise InputError(f"{path}: Cube size must be a positive number, got {size}")
        return trianglemesh.box(size), 0.0, None, False
    if kind not in _ROUND:
        raise InputError(f"{path}: cannot fracture a {kind}")
    radius = float(attr("radius", 1.0))
    height = float(attr("height", 2.0))
    if not (np.isfinite(radius) and np.isfinite(height)) or radius <= 0 or height < 0 or (
            kind in ("Cylinder", "Cone") and height <= 0):
        raise InputError(f"{path}: {kind} needs a positive radius and height (radius {radius}, height {height})")
    return _ROUND[kind](radius, height, axis_rotation(str(attr("axis", "Z"))), resolution)


def _sphere(radius: float, height: float, rot: np.ndarray, resolution: int):
    """A UV sphere of ``radius`` (height and axis do not apply), its chord error and exact normals."""
    from ..geometry import trianglemesh

    mesh = trianglemesh.uv_sphere(resolution // 2, resolution)
    plane_dist = np.abs(np.einsum("ij,ij->i", mesh.triangles_center, mesh.face_normals))

    def normals(p, faces):
        return p / np.linalg.norm(p, axis=1)[:, None]

    mesh.vertices = np.asarray(mesh.vertices) * radius
    return mesh, float(radius * (1.0 - plane_dist.min())), normals, True


def _circle_chord(radius: float, resolution: int) -> float:
    """The chord error of a circle of ``radius`` drawn with ``resolution`` segments."""
    return radius * (1.0 - np.cos(np.pi / resolution))


def _cylinder(radius: float, height: float, rot: np.ndarray, resolution: int):
    """A cylinder along ``rot``'s Z, its chord error and exact normals (caps flat, the side round)."""
    from ..geometry import trianglemesh

    mesh = trianglemesh.cylinder(height / radius, resolution)  # made at unit radius, then scaled

    def normals(p, faces):
        q, f = p @ rot.T, faces @ rot.T  # to the primitive's Z-up frame
        side = np.c_[q[:, 0], q[:, 1], np.zeros(len(q))]
        side /= np.maximum(np.linalg.norm(side, axis=1), 1e-300)[:, None]
        cap = np.abs(f[:, 2]) > 0.99  # a corner of a cap face (the rim's corners of side faces are side)
        n = np.where(cap[:, None], np.c_[np.zeros((len(q), 2)), np.sign(f[:, 2])], side)
        return n @ rot

    mesh.vertices = np.asarray(mesh.vertices) * radius @ rot
    return mesh, _circle_chord(radius, resolution), normals, True


def _cone(radius: float, height: float, rot: np.ndarray, resolution: int):
    """A cone along ``rot``'s Z, its chord error and exact normals (the base flat, the side sloped)."""
    from ..geometry import trianglemesh

    mesh = trianglemesh.cone(height / radius, resolution)
    mesh.vertices = mesh.vertices * radius
    slope = radius / height

    def normals(p, faces):
        q, f = p @ rot.T, faces @ rot.T
        base = f[:, 2] < -0.99  # a corner of the base face
        r = np.maximum(np.hypot(q[:, 0], q[:, 1]), 1e-300)
        side = np.c_[q[:, 0] / r, q[:, 1] / r, np.full(len(q), slope)]
        side /= np.linalg.norm(side, axis=1)[:, None]
        n = np.where(base[:, None], np.array([0.0, 0.0, -1.0]), side)
        return n @ rot

    mesh.vertices = np.asarray(mesh.vertices) @ rot
    return mesh, _circle_chord(radius, resolution), normals, True


def _capsule(radius: float, height: float, rot: np.ndarray, resolution: int):
    """A capsule along ``rot``'s Z (a sphere when ``height`` is 0), its chord error and exact normals."""
    from ..geometry import trianglemesh

    h = height / radius
    mesh = trianglemesh.capsule(h, resolution, resolution) if h > 0 else trianglemesh.uv_sphere(
        resolution // 2, resolution)
    half = height / 2.0

    def normals(p, faces):
        q = p @ rot.T
        c = np.c_[np.zeros(len(q)), np.zeros(len(q)), np.clip(q[:, 2], -half, half)]
        n = q - c
        return (n / np.linalg.norm(n, axis=1)[:, None]) @ rot

    mesh.vertices = np.asarray(mesh.vertices) * radius @ rot
    return mesh, _circle_chord(radius, resolution) * 1.5, normals, True


_ROUND = {"Sphere": _sphere, "Cylinder": _cylinder, "Cone": _cone, "Capsule": _capsule}


def invert(mesh) -> None:
    """Turn a mesh inside out, keeping its per-corner texture coordinates with their corners."""
    mesh.invert()
    if "corner_st" in mesh.metadata:
        mesh.metadata["corner_st"] = mesh.metadata["corner_st"][:, ::-1].copy()


def _corner_st(mesh_schema, slot_tris, idx, time) -> np.ndarray | None:
    """(t, 3, 2) the Mesh's ``primvars:st`` at the corners of its triangles (``slot_tris`` (t, 3):
    face-vertex slots), or None when it has no per-vertex or per-face-vertex texture coordinates."""
    from pxr import UsdGeom

    pv = UsdGeom.PrimvarsAPI(mesh_schema.GetPrim()).GetPrimvar("st")
    if not pv or not pv.HasValue():
        return None
    values = pv.ComputeFlattened(time)
    if values is None:
        return None
    st = np.asarray(values, dtype=np.float64).reshape(-1, 2)
    interpolation = pv.GetInterpolation()
    if interpolation in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying) and len(st) > idx.max():
        per_slot = st[idx]
    elif interpolation == UsdGeom.Tokens.faceVarying and len(st) == len(idx):
        per_slot = st
    else:
        return None
    return per_slot[slot_tris]


def merged_mesh(points: np.ndarray, triangles: np.ndarray):
    """A ``TriangleMesh`` of points (n, 3) and triangles (t, 3) with the points that coincide to
    ``MERGE_RELATIVE`` of the size made one (faces kept in order; no other processing)."""
    from ..geometry.trianglemesh import TriangleMesh

    size = float(np.ptp(points, axis=0).max()) if len(points) else 1.0
    step = MERGE_RELATIVE * max(size, np.finfo(float).tiny)
    key = np.round(points / step).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # keep the points in their first-seen order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return TriangleMesh(points[np.sort(first)], rank[inverse.reshape(-1)][triangles])


def mesh_prim(prim, time, repairs: list | None = None):
    """A Mesh prim as a closed ``TriangleMesh`` (polygons triangulated, concave ones ear-clipped), shaded as
    its subdivision scheme says, read at ``time``.

    repairs: None to refuse a mesh that is not closed; a list to try ``repair_mesh`` and append
    what it changed."""
    from pxr import UsdGeom

    from ..geometry.polygons import triangulate

    m = UsdGeom.Mesh(prim)
    pts = np.asarray(m.GetPointsAttr().Get(time) or [], dtype=np.float64).reshape(-1, 3)
    counts = np.asarray(m.GetFaceVertexCountsAttr().Get(time) or [], dtype=np.int64)
    idx = np.asarray(m.GetFaceVertexIndicesAttr().Get(time) or [], dtype=np.int64)
    path = prim.GetPath()
    if len(pts) < 4 or len(counts) < 4:
        raise InputError(f"{path}: the mesh has too few points or faces to be a closed solid")
    if counts.sum() != len(idx) or np.any(counts < 3) or idx.min() < 0 or idx.max() >= len(pts):
        raise InputError(f"{path}: invalid mesh topology (face counts and indices disagree)")
    if not np.all(np.isfinite(pts)):
        raise InputError(f"{path}: the mesh has points that are not finite numbers")
    slot_tris, tri_polygon = triangulate(pts[idx], counts, np.arange(len(idx)))
    mesh = merged_mesh(pts, idx[slot_tris])
    mesh.metadata["face_polygon"] = tri_polygon  # the source face of each triangle (its materials)
    corner_st = _corner_st(m, slot_tris, idx, time)
    if corner_st is not None and len(corner_st) == len(mesh.faces):
        mesh.metadata["corner_st"] = corner_st
    problem = edge_report(mesh)
    if repairs is not None and (problem or not mesh.is_winding_consistent or _not_solid(mesh)):
        mesh, changed = repair_mesh(mesh)
        if "corner_st" in mesh.metadata and changed:
            del mesh.metadata["corner_st"]
            changed.append("dropped the texture coordinates (the faces changed)")
        if changed:
            mesh.metadata.pop("face_polygon", None)
        repairs += [f"{path}: {c}" for c in changed]
        problem = edge_report(mesh)
    if problem:
        hint = "; --repair could not close it" if repairs is not None else "; --repair may fix it"
        raise InputError(f"{path}: {problem}{hint}")
    if mesh.volume < 0:
        invert(mesh)
    # USD's fallback subdivision is catmullClark: such a mesh is shaded smooth (normals come from
    # its vertex normals once it is in the shards' frame, see surface.interpolated_normals)
    smooth = m.GetSubdivisionSchemeAttr().Get() != UsdGeom.Tokens.none
    return mesh, 0.0, None, smooth


def _not_solid(mesh) -> bool:
    """A closed mesh whose bodies overlap or nest (``intersect.solidity_report``)."""
    from ..geometry.intersect import solidity_report

    scale = float(np.linalg.norm(np.ptp(np.asarray(mesh.vertices), axis=0)))
    return bool(solidity_report(np.asarray(mesh.vertices), np.asarray(mesh.faces), scale))
