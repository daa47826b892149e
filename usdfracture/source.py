"""Solids from USD prims and mesh files: tessellation, transforms, units, density and materials.

``load_source`` returns a ``Source``: the solid (convex, or any closed mesh) in the frame the shards
will live in (the source prim's parent, or the world when the parent's transform is not a
similarity), the stage metadata to copy, and what the source says about mass and physics materials.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .solids import ConvexSolid, MeshSolid, barycentric, open_edges, repair_mesh, solid_from_trimesh

USD_EXTENSIONS = (".usd", ".usda", ".usdc", ".usdz")
MESH_EXTENSIONS = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
SOLID_TYPES = ("Cube", "Sphere", "Cylinder", "Cone", "Capsule", "Mesh")
DEFAULT_DENSITY_SI = 1000.0  # kg/m^3, UsdPhysics' own default


@dataclass
class Source:
    """A solid to fracture and what the output stage needs to know about where it came from.

    solid: the ``ConvexSolid`` or ``MeshSolid`` in the shards' frame (stage units).
    stage: the opened ``Usd.Stage`` (an in-memory one for mesh files).
    prim_path: the source prim; parent_path: where the fracture root goes (its parent).
    world_frame: True when the solid is in world coordinates (the fracture root then resets the
        transform stack) because the parent's transform has shear or non-uniform scale.
    up_axis, meters_per_unit, kilograms_per_unit: stage metadata to author on the output.
    density: in stage units (kilograms_per_unit / meters_per_unit^3 of SI), or None.
    physics_material: path of the bound physics material, or None.
    render_material: path of the bound (all-purpose) material, or None.
    chord_error: largest distance between the curved surface and its tessellation (stage units).
    smooth: True if the source surface is shaded smooth; ``surface_normals`` then gives normals.
    repairs: what ``--repair`` changed in the source mesh (empty when nothing was repaired).
    """

    solid: ConvexSolid | MeshSolid
    stage: object
    path: str
    prim_path: str
    parent_path: str
    world_frame: bool
    up_axis: str
    meters_per_unit: float
    kilograms_per_unit: float
    density: float | None = None
    physics_material: str | None = None
    render_material: str | None = None
    chord_error: float = 0.0
    smooth: bool = False
    is_mesh_file: bool = False
    has_collision: bool = False
    has_rigid_body: bool = False
    repairs: list = field(default_factory=list)
    _normal_fn: object = field(default=None, repr=False)
    _st_fn: object = field(default=None, repr=False)

    @property
    def has_st(self) -> bool:
        """Whether the source surface carries texture coordinates (``surface_st``)."""
        return self._st_fn is not None

    def surface_st(self, points: np.ndarray, surface_ids: np.ndarray) -> np.ndarray:
        """(n, 2) the source's texture coordinates at points (n, 3) on surfaces ``surface_ids``."""
        return self._st_fn(points, surface_ids)

    def surface_normals(self, points: np.ndarray, face_normals: np.ndarray, planes: np.ndarray) -> np.ndarray:
        """(n, 3) shading normals at points (n, 3) on the source surface, each on surface ``planes``
        (n,) (a plane of a ``ConvexSolid``, a triangle of a ``MeshSolid``); flat sources return
        their face normals (n, 3) unchanged."""
        if not self.smooth or self._normal_fn is None:
            return face_normals
        return self._normal_fn(points, face_normals, planes)


def load_source(path: str, prim: str | None = None, *, resolution: int = 48, repair: bool = False) -> Source:
    """Open ``path`` (USD layer or mesh file) and pick the solid prim to fracture.

    repair: try to close and re-orient a Mesh that is not a closed, consistently wound solid
    (``Source.repairs`` says what changed); without it such a mesh is refused."""
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file")
    if not os.path.isfile(path) or not os.access(path, os.R_OK):
        raise InputError(f"{path}: not a readable file")
    if isinstance(resolution, bool) or not isinstance(resolution, int) or resolution < 8:
        raise InputError(f"--resolution must be an integer >= 8, got {resolution!r}")
    ext = os.path.splitext(path)[1].lower()
    if ext in MESH_EXTENSIONS:
        return _load_mesh_file(path, prim, resolution, repair)
    if ext not in USD_EXTENSIONS:
        raise InputError(
            f"{path}: unknown file type {ext!r}; give a USD layer ({', '.join(USD_EXTENSIONS)}) "
            f"or a mesh file ({', '.join(MESH_EXTENSIONS)})"
        )
    return _source_from_stage(open_usd(path), path, prim, resolution, repair)


def open_usd(path: str):
    """Open a USD stage, or raise ``InputError`` naming the file and what is wrong with it."""
    from pxr import Tf, Usd

    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    try:
        stage = Usd.Stage.Open(path)
    except Tf.ErrorException as e:
        raise InputError(f"{path}: cannot be read as USD ({str(e).strip().splitlines()[-1]})") from None
    if stage is None:
        raise InputError(f"{path}: cannot be read as USD")
    return stage


def _load_mesh_file(path: str, prim: str | None, resolution: int, repair: bool) -> Source:
    import trimesh
    from pxr import Sdf, Usd, UsdGeom, UsdPhysics, Vt

    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as e:  # trimesh raises many kinds; the message names the problem
        raise InputError(f"{path}: cannot be read as a mesh ({e})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError(f"{path}: contains no triangles")
    name = _prim_name(os.path.splitext(os.path.basename(path))[0])
    if prim is not None and prim != f"/World/{name}":
        raise InputError(f"--prim {prim}: a mesh file has one solid, /World/{name}; omit --prim")
    stage = Usd.Stage.CreateInMemory()
    up = "Y" if path.lower().endswith((".glb", ".gltf", ".obj")) else "Z"
    UsdGeom.SetStageUpAxis(stage, up)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    m = UsdGeom.Mesh.Define(stage, f"/World/{name}")
    m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(mesh.vertices, np.float32)))
    m.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(mesh.faces), 3, np.int32)))
    m.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(mesh.faces, np.int32).reshape(-1)))
    m.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    uv = getattr(mesh.visual, "uv", None)
    if uv is not None and len(uv) == len(mesh.vertices):
        UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex).Set(
            Vt.Vec2fArray.FromNumpy(np.asarray(uv, np.float32)))
    lo, hi = mesh.bounds
    m.CreateExtentAttr([tuple(map(float, lo)), tuple(map(float, hi))])
    src = _source_from_stage(stage, path, f"/World/{name}", resolution, repair)
    src.is_mesh_file = True
    return src


def _prim_name(stem: str) -> str:
    from pxr import Tf

    name = Tf.MakeValidIdentifier(stem) or "Mesh"
    return name


def solid_prims(stage) -> list:
    """Prims of the solid types under the default prim (or the whole stage), in traversal order."""
    from pxr import Usd

    root = stage.GetDefaultPrim() or stage.GetPseudoRoot()
    return [p for p in Usd.PrimRange(root) if p.GetTypeName() in SOLID_TYPES and p.IsActive()]


def _source_from_stage(stage, path: str, prim_path: str | None, resolution: int, repair: bool = False) -> Source:
    from pxr import Sdf, Usd, UsdGeom, UsdPhysics

    if prim_path is not None:
        if not Sdf.Path.IsValidPathString(prim_path) or not Sdf.Path(prim_path).IsAbsolutePath():
            raise InputError(f"--prim {prim_path}: not an absolute prim path (like /World/Cube)")
        prim = stage.GetPrimAtPath(prim_path)
        if not prim:
            raise InputError(f"{path}: no prim at {prim_path}")
        if prim.GetTypeName() not in SOLID_TYPES:
            raise InputError(
                f"{path}: {prim_path} is a {prim.GetTypeName() or 'typeless prim'}, not a solid "
                f"({', '.join(SOLID_TYPES)})"
            )
    else:
        found = solid_prims(stage)
        if not found:
            raise InputError(f"{path}: no solid prim ({', '.join(SOLID_TYPES)}) to fracture")
        if len(found) > 1:
            names = ", ".join(str(p.GetPath()) for p in found[:10])
            more = f" and {len(found) - 10} more" if len(found) > 10 else ""
            raise InputError(f"{path}: several solids ({names}{more}); pick one with --prim")
        prim = found[0]
    parent = prim.GetParent()
    if parent.IsPseudoRoot():
        raise InputError(
            f"{path}: {prim.GetPath()} is a root prim; put it under an Xform (like /World) so the "
            "shards can sit next to it"
        )
    repairs = []
    mesh, chord, normal_fn, smooth = _tessellate(prim, resolution, repairs if repair else None)
    to_world = _row_transform(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    parent_to_world = _row_transform(UsdGeom.Xformable(parent).ComputeLocalToWorldTransform(Usd.TimeCode.Default())) \
        if parent.IsA(UsdGeom.Xformable) else np.eye(4)
    world_frame = not _is_similarity(parent_to_world[:3, :3])
    frame = to_world if world_frame else to_world @ np.linalg.inv(parent_to_world)
    if not _is_similarity(parent_to_world[:3, :3]) and np.linalg.det(parent_to_world[:3, :3]) == 0:
        raise InputError(f"{path}: {parent.GetPath()} has a singular transform")
    lin, shift = frame[:3, :3], frame[3, :3]
    if abs(np.linalg.det(lin)) < 1e-300:
        raise InputError(f"{path}: {prim.GetPath()} has a singular (zero-scale) transform")
    mesh = mesh.copy()
    mesh.vertices = np.asarray(mesh.vertices) @ lin + shift
    if np.linalg.det(lin) < 0:
        _invert(mesh)
    try:
        solid = solid_from_trimesh(mesh)
    except InputError as e:
        raise InputError(f"{path}: {prim.GetPath()}: {e}") from None
    # chord error scales with the transform (bounded by the largest stretch)
    chord *= float(np.linalg.norm(lin, 2))

    def analytic_normals(points, face_normals, planes):
        inverse = np.linalg.inv(lin)
        local = (points - shift) @ inverse
        local_faces = face_normals @ lin.T  # normals turn with the inverse transpose: back with lin^T
        local_faces /= np.linalg.norm(local_faces, axis=1)[:, None]
        n = normal_fn(local, local_faces) @ inverse.T
        return n / np.linalg.norm(n, axis=1)[:, None]

    corner_st = mesh.metadata.get("corner_st")
    locate = surface_locator(mesh, solid) if (smooth and normal_fn is None) or corner_st is not None else None
    if not smooth:
        surface_normals = None
    elif normal_fn is None:  # a smooth Mesh: interpolate its vertex normals
        surface_normals = interpolated_normals(locate, mesh)
    else:  # a curved primitive: its exact normals
        surface_normals = analytic_normals
    surface_st = interpolated_st(locate, corner_st) if corner_st is not None else None

    up = str(UsdGeom.GetStageUpAxis(stage))
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    kpu = float(UsdPhysics.GetStageKilogramsPerUnit(stage))
    phys_mat, render_mat = _bound_materials(prim)
    density = _source_density(prim, phys_mat, solid.volume, stage)
    return Source(
        solid=solid, stage=stage, path=path, prim_path=str(prim.GetPath()), parent_path=str(parent.GetPath()),
        world_frame=world_frame, up_axis=up, meters_per_unit=mpu, kilograms_per_unit=kpu, density=density,
        physics_material=phys_mat, render_material=render_mat, chord_error=chord, smooth=smooth,
        has_collision=prim.HasAPI(UsdPhysics.CollisionAPI), has_rigid_body=prim.HasAPI(UsdPhysics.RigidBodyAPI),
        repairs=repairs, _normal_fn=surface_normals, _st_fn=surface_st,
    )


def _row_transform(gf_matrix) -> np.ndarray:
    """(4, 4) float64 row-vector transform, USD's convention (points @ m[:3, :3] + m[3, :3]) from a Gf.Matrix4d."""
    return np.array(gf_matrix, dtype=np.float64).reshape(4, 4)


def _is_similarity(lin: np.ndarray, tol: float = 1e-9) -> bool:
    """True when ``lin`` (3, 3) is a rotation times a uniform scale (no shear, no non-uniform scale)."""
    gram = lin @ lin.T
    s2 = np.trace(gram) / 3.0
    return s2 > 0 and np.allclose(gram, s2 * np.eye(3), atol=tol * s2)


def _axis_rotation(axis: str) -> np.ndarray:
    """(3, 3) row-vector rotation taking the local +Z axis of trimesh primitives to USD ``axis``."""
    return {"Z": np.eye(3), "X": np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], float),
            "Y": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)}[axis]


def _tessellate(prim, resolution: int, repairs: list | None = None):
    """(trimesh in prim-local coordinates, chord error, normal function, smooth?) of a solid prim."""
    import trimesh

    kind = prim.GetTypeName()
    path = prim.GetPath()

    def attr(name, default):
        a = prim.GetAttribute(name)
        v = a.Get() if a else None
        return default if v is None else v

    if kind == "Cube":
        size = float(attr("size", 2.0))
        if size <= 0:
            raise InputError(f"{path}: Cube size must be positive, got {size}")
        box = trimesh.creation.box(extents=[size] * 3)
        return box, 0.0, None, False
    if kind == "Mesh":
        return _mesh_prim(prim, repairs)
    radius = float(attr("radius", 1.0))
    height = float(attr("height", 2.0))
    axis = str(attr("axis", "Z"))
    if radius <= 0 or (kind != "Sphere" and height <= 0 and kind != "Capsule") or height < 0:
        raise InputError(f"{path}: {kind} needs a positive radius and height (radius {radius}, height {height})")
    rot = _axis_rotation(axis)
    circle_chord = radius * (1.0 - np.cos(np.pi / resolution))
    if kind == "Sphere":
        mesh = trimesh.creation.uv_sphere(radius=radius, count=[resolution // 2 + 1, resolution])

        def normals(p, faces):
            return p / np.linalg.norm(p, axis=1)[:, None]

        plane_dist = np.abs(np.einsum("ij,ij->i", mesh.triangles_center, mesh.face_normals))
        return mesh, float(radius - plane_dist.min()), normals, True
    if kind == "Cylinder":
        mesh = trimesh.creation.cylinder(radius=radius, height=height, sections=resolution)
        half = height / 2.0

        def normals(p, faces):
            q, f = p @ rot.T, faces @ rot.T  # to the primitive's Z-up frame
            side = np.c_[q[:, 0], q[:, 1], np.zeros(len(q))]
            side /= np.maximum(np.linalg.norm(side, axis=1), 1e-300)[:, None]
            cap = np.abs(f[:, 2]) > 0.99  # a corner of a cap face (the rim's corners of side faces are side)
            n = np.where(cap[:, None], np.c_[np.zeros((len(q), 2)), np.sign(f[:, 2])], side)
            return n @ rot

        mesh.vertices = np.asarray(mesh.vertices) @ rot
        return mesh, circle_chord, normals, True
    if kind == "Cone":
        mesh = trimesh.creation.cone(radius=radius, height=height, sections=resolution)
        mesh.vertices = np.asarray(mesh.vertices) - [0.0, 0.0, height / 2.0]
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
        return mesh, circle_chord, normals, True
    if kind == "Capsule":
        mesh = trimesh.creation.capsule(height=height, radius=radius, count=[resolution, resolution])
        half = height / 2.0

        def normals(p, faces):
            q = p @ rot.T
            c = np.c_[np.zeros(len(q)), np.zeros(len(q)), np.clip(q[:, 2], -half, half)]
            n = q - c
            return (n / np.linalg.norm(n, axis=1)[:, None]) @ rot

        mesh.vertices = np.asarray(mesh.vertices) @ rot
        return mesh, circle_chord * 1.5, normals, True
    raise InputError(f"{path}: cannot fracture a {kind}")


def _invert(mesh) -> None:
    """Turn a trimesh inside out, keeping its per-corner texture coordinates with their corners."""
    mesh.invert()
    if "corner_st" in mesh.metadata:
        mesh.metadata["corner_st"] = mesh.metadata["corner_st"][:, ::-1].copy()


def _corner_st(mesh_schema, slot_tris, idx) -> np.ndarray | None:
    """(t, 3, 2) the Mesh's ``primvars:st`` at the corners of its triangles (``slot_tris`` (t, 3):
    face-vertex slots), or None when it has no per-vertex or per-face-vertex texture coordinates."""
    from pxr import UsdGeom

    pv = UsdGeom.PrimvarsAPI(mesh_schema.GetPrim()).GetPrimvar("st")
    if not pv or not pv.HasValue():
        return None
    values = pv.ComputeFlattened()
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


def _mesh_prim(prim, repairs: list | None = None):
    """A Mesh prim as a closed trimesh (fan-triangulated polygons), shaded as its subdivision says.

    repairs: None to refuse a mesh that is not closed; a list to try ``repair_mesh`` and append
    what it changed."""
    import trimesh
    from pxr import UsdGeom

    m = UsdGeom.Mesh(prim)
    pts = np.asarray(m.GetPointsAttr().Get() or [], dtype=np.float64).reshape(-1, 3)
    counts = np.asarray(m.GetFaceVertexCountsAttr().Get() or [], dtype=np.int64)
    idx = np.asarray(m.GetFaceVertexIndicesAttr().Get() or [], dtype=np.int64)
    path = prim.GetPath()
    if len(pts) < 4 or len(counts) < 4:
        raise InputError(f"{path}: the mesh has too few points or faces to be a closed solid")
    if counts.sum() != len(idx) or np.any(counts < 3) or idx.min() < 0 or idx.max() >= len(pts):
        raise InputError(f"{path}: invalid mesh topology (face counts and indices disagree)")
    from .polygons import triangulate

    slot_tris, _ = triangulate(pts[idx], counts, np.arange(len(idx)))  # concave polygons ear-clipped
    mesh = trimesh.Trimesh(pts, idx[slot_tris], process=True)  # merges vertices; keeps the faces in order
    corner_st = _corner_st(m, slot_tris, idx)
    if corner_st is not None and len(corner_st) == len(mesh.faces):
        mesh.metadata["corner_st"] = corner_st
    if repairs is not None and not (mesh.is_watertight and mesh.is_winding_consistent):
        mesh, changed = repair_mesh(mesh)
        if "corner_st" in mesh.metadata and changed:
            del mesh.metadata["corner_st"]
            changed.append("dropped the texture coordinates (the faces changed)")
        repairs += [f"{path}: {c}" for c in changed]
    bad = open_edges(mesh)
    if len(bad):
        hint = "; --repair could not close it" if repairs is not None else "; --repair may fix it"
        raise InputError(
            f"{path}: the mesh is not closed ({len(bad)} edges are not shared by exactly two faces, "
            f"first near {mesh.vertices[bad[0, 0]].round(6).tolist()}){hint}"
        )
    if mesh.volume < 0:
        _invert(mesh)
    # USD's fallback subdivision is catmullClark: such a mesh is shaded smooth (normals come from
    # its vertex normals once it is in the shards' frame, see surface_locator)
    smooth = m.GetSubdivisionSchemeAttr().Get() != UsdGeom.Tokens.none
    return mesh, 0.0, None, smooth


def surface_locator(mesh, solid):
    """locate(points (n, 3), surface_ids (n,)) -> (triangle (n,), weights (n, 3)): the triangle of
    ``mesh`` (in the shards' frame) holding each point on the source surface, and the point's
    barycentric weights in it.

    For a ``MeshSolid`` the surface id is the triangle itself. For a ``ConvexSolid`` it is a solid
    plane: the mesh triangles on that plane are the candidates, and the one holding the point
    (largest smallest barycentric coordinate) is used."""
    tris = np.asarray(mesh.triangles)  # (t, 3, 3)

    if isinstance(solid, MeshSolid):
        def locate(points, triangles):
            wts = barycentric(points, tris[triangles, 0], tris[triangles, 1], tris[triangles, 2])
            return triangles, np.clip(wts, 0.0, 1.0)

        return locate
    centres = tris.mean(axis=1)
    tri_normals = np.asarray(mesh.face_normals)
    plane_of_tri = np.empty(len(tris), np.int64)
    for lo in range(0, len(tris), 4096):
        fit = tri_normals[lo : lo + 4096] @ solid.normals.T
        fit -= np.abs(centres[lo : lo + 4096] @ solid.normals.T - solid.offsets) / solid.scale
        plane_of_tri[lo : lo + 4096] = np.argmax(fit, axis=1)
    order = np.argsort(plane_of_tri, kind="stable")
    starts = np.searchsorted(plane_of_tri[order], np.arange(len(solid.normals) + 1))

    def locate(points, planes):
        tri = np.empty(len(points), np.int64)
        wts = np.empty((len(points), 3))
        for k in np.unique(planes):
            at = np.flatnonzero(planes == k)
            cand = order[starts[k] : starts[k + 1]]
            if len(cand) == 0:
                cand = np.arange(len(tris))
            bary = barycentric(points[at][:, None, :], tris[cand, 0][None], tris[cand, 1][None],
                               tris[cand, 2][None])  # (p, m, 3)
            best = np.argmax(bary.min(axis=2), axis=1)
            tri[at] = cand[best]
            wts[at] = np.clip(bary[np.arange(len(at)), best], 0.0, 1.0)
        return tri, wts

    return locate


def interpolated_normals(locate, mesh):
    """normals(points, face_normals, surface_ids) -> (n, 3): the mesh's vertex normals interpolated
    at the points (the face normals are not needed)."""
    vertex_normals = np.asarray(mesh.vertex_normals)[np.asarray(mesh.faces)]  # (t, 3, 3)

    def normals(points, face_normals, surface_ids):
        tri, wts = locate(points, surface_ids)
        n = np.einsum("pi,pij->pj", wts, vertex_normals[tri])
        return n / np.linalg.norm(n, axis=1)[:, None]

    return normals


def interpolated_st(locate, corner_st: np.ndarray):
    """st(points, surface_ids) -> (n, 2): texture coordinates ``corner_st`` (t, 3, 2), given at the
    corners of each mesh triangle, interpolated at the points."""

    def st(points, surface_ids):
        tri, wts = locate(points, surface_ids)
        return np.einsum("pi,pij->pj", wts, corner_st[tri])

    return st


def _bound_materials(prim):
    """(physics material path or None, all-purpose material path or None) bound to the prim."""
    from pxr import UsdPhysics, UsdShade

    api = UsdShade.MaterialBindingAPI(prim)
    phys, _ = api.ComputeBoundMaterial("physics")
    render, _ = api.ComputeBoundMaterial()
    phys_path = str(phys.GetPath()) if phys and phys.GetPrim().HasAPI(UsdPhysics.MaterialAPI) else None
    render_path = str(render.GetPath()) if render else None
    return phys_path, render_path


def _source_density(prim, physics_material: str | None, volume: float, stage) -> float | None:
    """Density in stage units from the source's MassAPI (density, else mass / volume), else its
    physics material's density, else None."""
    from pxr import UsdPhysics

    if prim.HasAPI(UsdPhysics.MassAPI):
        api = UsdPhysics.MassAPI(prim)
        d = api.GetDensityAttr().Get()
        if d is not None and d > 0:
            return float(d)
        m = api.GetMassAttr().Get()
        if m is not None and m > 0:
            return float(m) / volume
    if physics_material:
        mat = UsdPhysics.MaterialAPI(stage.GetPrimAtPath(physics_material))
        d = mat.GetDensityAttr().Get()
        if d is not None and d > 0:
            return float(d)
    return None
