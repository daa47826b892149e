"""Solids from USD prims and mesh files: the frame the shards live in, units, density and materials.

``load_source`` returns a ``Source``: the solid (convex, or any closed mesh) in the *root frame*,
the frame the fracture root puts its shards in, the stage metadata to copy, and what the source
says about mass and physics materials.

The root frame has no scale and no mirror: its origin is the centre of the solid (so float32
shard points keep their precision however far the asset is from the world origin) and its axes are
the parent's, with the parent's uniform scale or mirror taken out (so masses, inertia and break
forces are in world units, and shards are wound outward in the world). Under a parent with shear
or non-uniform scale the root resets the transform stack and its axes are the world's.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from ..geometry.dedup import indexed
from ..errors import InputError
from ..geometry.solids import ConvexSolid, MeshSolid, solid_from_trimesh
from ..geometry.surface import interpolated_normals, interpolated_st, surface_locator
from .tessellate import invert, tessellate

USD_EXTENSIONS = (".usd", ".usda", ".usdc", ".usdz")
MESH_EXTENSIONS = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
SOLID_TYPES = ("Cube", "Sphere", "Cylinder", "Cone", "Capsule", "Mesh")


@dataclass(frozen=True)
class RootFrame:
    """Where the fracture root sits in its parent: ``translate`` (3,) (parent units) and a uniform
    ``scale`` (1 / the parent's signed scale; 1.0: none), or, with ``reset``, the transform stack
    reset and ``translate`` in world units. ``to_root``: (rotation (3, 3), origin (3,)) with
    x_root = (x_world - origin) @ rotation.T for row vectors; ``parent_to_world`` (4, 4) row-vector."""

    translate: np.ndarray
    scale: float
    reset: bool
    rotation: np.ndarray
    origin: np.ndarray
    parent_to_world: np.ndarray

    def from_parent(self, points: np.ndarray) -> np.ndarray:
        """(n, 3) points given in the parent's frame, in the root frame."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        world = p @ self.parent_to_world[:3, :3] + (self.parent_to_world[3, :3] - self.origin)
        return world @ self.rotation.T


@dataclass
class Source:
    """A solid to fracture and what the output stage needs to know about where it came from.

    solid: the ``ConvexSolid`` or ``MeshSolid`` in the root frame (stage units).
    stage: the opened ``Usd.Stage`` (an in-memory one for mesh files).
    prim_path: the source prim; parent_path: where the fracture root goes (its parent);
    frame: the ``RootFrame``; time: the time code the source was read at (None: default).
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
    frame: RootFrame
    up_axis: str
    meters_per_unit: float
    kilograms_per_unit: float
    time: float | None = None
    density: float | None = None
    physics_material: str | None = None
    render_material: str | None = None
    chord_error: float = 0.0
    smooth: bool = False
    is_mesh_file: bool = False
    has_collision: bool = False
    has_rigid_body: bool = False
    repairs: list = field(default_factory=list)
    surface_materials: list = field(default_factory=list)
    _normal_fn: object = field(default=None, repr=False)
    _st_fn: object = field(default=None, repr=False)
    _material_fn: object = field(default=None, repr=False)

    def surface_material(self, points: np.ndarray, surface_ids: np.ndarray) -> np.ndarray:
        """(n,) int the source's own material (an index into ``surface_materials``; -1: the
        source's whole-prim one) of the surface faces through points (n, 3) on ``surface_ids``."""
        if self._material_fn is None:
            return np.full(len(points), -1, np.int64)
        return self._material_fn(points, surface_ids)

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


def load_source(path: str, prim: str | None = None, *, resolution: int = 48, repair: bool = False,
                time: float | None = None) -> Source:
    """Open ``path`` (USD layer or mesh file) and pick the solid prim to fracture.

    repair: try to close and re-orient a Mesh that is not a closed, consistently wound solid
    (``Source.repairs`` says what changed); without it such a mesh is refused.
    time: the time code to read the source at; None reads the default values, or the stage's start
    time code when the source or its transforms are animated."""
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file")
    if not os.path.isfile(path) or not os.access(path, os.R_OK):
        raise InputError(f"{path}: not a readable file")
    ext = os.path.splitext(path)[1].lower()
    if ext in MESH_EXTENSIONS:
        return _load_mesh_file(path, prim, resolution, repair)
    if ext not in USD_EXTENSIONS:
        raise InputError(
            f"{path}: unknown file type {ext!r}; give a USD layer ({', '.join(USD_EXTENSIONS)}) "
            f"or a mesh file ({', '.join(MESH_EXTENSIONS)})"
        )
    return _source_from_stage(open_usd(path), path, prim, resolution, repair, time)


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
    """A mesh file as a one-Mesh stage in memory (Z up for STL / PLY / OFF, Y up for OBJ / glTF,
    metres): flat shaded (per-face normals, ``subdivisionScheme = "none"``), with its UVs."""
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
    face_normals = np.asarray(mesh.face_normals, np.float32)
    distinct, _, index = indexed(face_normals, np.zeros(len(face_normals), np.int64), 1)  # coplanar triangles share one
    normals = UsdGeom.PrimvarsAPI(m).CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.uniform)
    normals.Set(Vt.Vec3fArray.FromNumpy(distinct))
    normals.SetIndices(Vt.IntArray.FromNumpy(index))
    uv = getattr(mesh.visual, "uv", None)
    if uv is not None and len(uv) == len(mesh.vertices):
        UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex).Set(
            Vt.Vec2fArray.FromNumpy(np.asarray(uv, np.float32)))
    lo, hi = mesh.bounds
    m.CreateExtentAttr([tuple(map(float, lo)), tuple(map(float, hi))])
    try:
        src = _source_from_stage(stage, path, f"/World/{name}", resolution, repair, None)
    except InputError as e:  # the prim is ours: name the user's file instead
        message = str(e)
        named = message.replace(f"{path}: /World/{name}", path, 1) if message.startswith(f"{path}: /World/{name}") \
            else message.replace(f"/World/{name}", path, 1)
        raise InputError(named) from None
    src.is_mesh_file = True
    return src


def _prim_name(stem: str) -> str:
    from pxr import Tf

    return Tf.MakeValidIdentifier(stem) or "Mesh"


def solid_prims(stage) -> list:
    """Prims of the solid types under the default prim (or the whole stage), in traversal order."""
    from pxr import Usd

    root = stage.GetDefaultPrim() or stage.GetPseudoRoot()
    return [p for p in Usd.PrimRange(root) if p.GetTypeName() in SOLID_TYPES and p.IsActive()]


def _pick_prim(stage, path: str, prim_path: str | None):
    from pxr import Sdf

    if prim_path is not None:
        if not Sdf.Path.IsValidPathString(prim_path) or not Sdf.Path(prim_path).IsAbsolutePath():
            raise InputError(f"--prim {prim_path}: not an absolute prim path (like /World/Cube)")
        prim = stage.GetPrimAtPath(prim_path)
        if not prim:
            raise InputError(f"{path}: no prim at {prim_path}")
        if prim.GetTypeName() not in SOLID_TYPES:
            raise InputError(f"{path}: {prim_path} is a {prim.GetTypeName() or 'typeless prim'}, not a solid "
                             f"({', '.join(SOLID_TYPES)})")
        return prim
    found = solid_prims(stage)
    if not found:
        raise InputError(f"{path}: no solid prim ({', '.join(SOLID_TYPES)}) to fracture")
    if len(found) > 1:
        names = ", ".join(str(p.GetPath()) for p in found[:10])
        more = f" and {len(found) - 10} more" if len(found) > 10 else ""
        raise InputError(f"{path}: several solids ({names}{more}); pick one with --prim")
    return found[0]


def _check_placement(prim, path: str) -> None:
    """Refuse sources whose shards could not be authored next to them, or would mean something else."""
    from pxr import UsdPhysics

    parent = prim.GetParent()
    if parent.IsPseudoRoot():
        raise InputError(f"{path}: {prim.GetPath()} is a root prim; put it under an Xform (like /World) so the "
                         "shards can sit next to it")
    if prim.IsInstanceProxy() or prim.IsInstance():
        holder = prim
        while holder and not holder.IsInstance():
            holder = holder.GetParent()
        raise InputError(f"{path}: {prim.GetPath()} is inside the instance {holder.GetPath()}, whose prims cannot be "
                         "edited; set instanceable = false on it, or fracture the prototype's source")
    ancestor = parent
    while ancestor and not ancestor.IsPseudoRoot():
        if ancestor.HasAPI(UsdPhysics.RigidBodyAPI):
            raise InputError(f"{path}: {ancestor.GetPath()} is a rigid body holding {prim.GetPath()}; its shards "
                             "would be rigid bodies inside a rigid body. Fracture a solid outside it, or remove its "
                             "PhysicsRigidBodyAPI first")
        ancestor = ancestor.GetParent()
    if "fracture" in parent.GetVariantSets().GetNames():
        raise InputError(f"{path}: {parent.GetPath()} already has a variant set named 'fracture' (fractured already?); "
                         "fracture the original stage, or rename that variant set")
    schemas = parent.GetMetadata("apiSchemas")
    bonds = parent.GetChild("Bonds")
    if schemas is not None and "UsdFractureAPI" in schemas.GetAddedOrExplicitItems() and bonds:
        raise InputError(f"{path}: {prim.GetPath()} is a shard of a glued fracture; fracturing it again would "
                         f"leave its bonds in {bonds.GetPath()} to neighbours it no longer has. Build the original "
                         "source again with more shards (or sites where you want them)")


def _read_time(stage, prim, time):
    """The ``Usd.TimeCode`` to read the source at, and the value to record (None: default)."""
    from pxr import Usd, UsdGeom

    if time is not None:
        if not np.isfinite(time):
            raise InputError(f"--time must be a finite time code, got {time}")
        return Usd.TimeCode(float(time)), float(time)
    animated = any(a.GetNumTimeSamples() > 1 for a in prim.GetAttributes())
    p = prim
    while p and not p.IsPseudoRoot():
        if p.IsA(UsdGeom.Xformable) and UsdGeom.Xformable(p).TransformMightBeTimeVarying():
            animated = True
        p = p.GetParent()
    if not animated:
        return Usd.TimeCode.Default(), None
    start = float(stage.GetStartTimeCode())
    return Usd.TimeCode(start), start


def _root_frame(prim, time, path) -> tuple[RootFrame, np.ndarray, np.ndarray]:
    """(root frame, linear part (3, 3), shift (3,)) with x_root = x_prim @ linear + shift."""
    from pxr import UsdGeom

    parent = prim.GetParent()
    to_world = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time), dtype=np.float64)
    parent_to_world = np.array(UsdGeom.Xformable(parent).ComputeLocalToWorldTransform(time), dtype=np.float64) \
        if parent.IsA(UsdGeom.Xformable) else np.eye(4)
    for name, m in ((prim.GetPath(), to_world), (parent.GetPath(), parent_to_world)):
        if not np.all(np.isfinite(m)):
            raise InputError(f"{path}: {name} has a transform that is not finite numbers")
    det = np.linalg.det(to_world[:3, :3])
    if not abs(det) > 1e-300:
        raise InputError(f"{path}: {prim.GetPath()} has a singular (zero-scale) transform")
    p_lin = parent_to_world[:3, :3]
    if _is_similarity(p_lin):
        s = float(np.cbrt(np.linalg.det(p_lin)))  # signed: a mirror gives a negative scale
        rotation, reset = p_lin / s, False
    else:
        s, rotation, reset = 1.0, np.eye(3), True
    # the origin (``_place``) is the centre of the solid's bounds in the world
    return RootFrame(np.zeros(3), 1.0 / s, reset, rotation, np.zeros(3), parent_to_world), to_world, det


def _place(frame: RootFrame, to_world, vertices: np.ndarray):
    """(frame with its origin at the centre of the solid, x_root for the prim's vertices)."""
    lin, shift = to_world[:3, :3], to_world[3, :3]
    local = vertices @ lin
    lo, hi = local.min(axis=0) + shift, local.max(axis=0) + shift
    origin = (lo + hi) / 2.0
    root = (local + (shift - origin)) @ frame.rotation.T
    p = frame.parent_to_world
    translate = origin if frame.reset else (origin - p[3, :3]) @ np.linalg.inv(p[:3, :3])
    return RootFrame(translate, frame.scale, frame.reset, frame.rotation, origin, p), root


def _source_from_stage(stage, path: str, prim_path: str | None, resolution: int, repair: bool, time) -> Source:
    from pxr import UsdGeom, UsdPhysics

    prim = _pick_prim(stage, path, prim_path)
    _check_placement(prim, path)
    code, recorded = _read_time(stage, prim, time)
    repairs = []
    mesh, chord, normal_fn, smooth = tessellate(prim, resolution, code, repairs if repair else None)
    frame, to_world, det = _root_frame(prim, code, path)
    frame, root_points = _place(frame, to_world, np.asarray(mesh.vertices, dtype=np.float64))
    mesh = mesh.copy()
    mesh.vertices = root_points
    if det < 0:
        invert(mesh)
    try:
        solid = solid_from_trimesh(mesh)
    except InputError as e:
        raise InputError(f"{path}: {prim.GetPath()}: {e}") from None
    lin = to_world[:3, :3] @ frame.rotation.T  # prim frame -> root frame (row vectors)
    offset = (to_world[3, :3] - frame.origin) @ frame.rotation.T
    chord *= float(np.linalg.norm(lin, 2))  # chord error scales with the transform (its largest stretch)
    surface_normals, surface_st = _surface_functions(mesh, solid, smooth, normal_fn, lin, offset)
    phys_mat, render_mat = _bound_materials(prim)
    face_materials, material_fn = _face_materials(prim, mesh, solid, code, repairs)
    return Source(
        solid=solid, stage=stage, path=path, prim_path=str(prim.GetPath()), parent_path=str(prim.GetParent().GetPath()),
        frame=frame, up_axis=str(UsdGeom.GetStageUpAxis(stage)), time=recorded,
        meters_per_unit=float(UsdGeom.GetStageMetersPerUnit(stage)),
        kilograms_per_unit=float(UsdPhysics.GetStageKilogramsPerUnit(stage)),
        density=_source_density(prim, phys_mat, solid.volume, stage, code), physics_material=phys_mat,
        render_material=render_mat, chord_error=chord, smooth=smooth,
        has_collision=prim.HasAPI(UsdPhysics.CollisionAPI), has_rigid_body=prim.HasAPI(UsdPhysics.RigidBodyAPI),
        repairs=repairs, surface_materials=face_materials, _normal_fn=surface_normals, _st_fn=surface_st,
        _material_fn=material_fn,
    )


def _face_materials(prim, mesh, solid, time, repairs: list):
    """(material paths, material(points, surface_ids) -> (n,) int or None): the materials a Mesh
    source binds to its faces through ``materialBind`` GeomSubsets, and which one a point on the
    source's surface has (-1: none, the prim's own binding). A convex source's surface ids are its
    planes: a point takes the material of the source triangle it lies in."""
    from pxr import UsdGeom, UsdShade

    if not prim.IsA(UsdGeom.Mesh):
        return [], None
    subsets = UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets()
    if not subsets:
        return [], None
    polygon = mesh.metadata.get("face_polygon")
    if polygon is None:  # --repair changed the faces: which material each had is lost
        repairs.append(f"{prim.GetPath()}: dropped the per-face materials (the faces changed)")
        return [], None
    n_faces = len(UsdGeom.Mesh(prim).GetFaceVertexCountsAttr().Get(time) or [])
    face_material = np.full(n_faces, -1, np.int64)
    paths = []
    for subset in subsets:
        material, _ = UsdShade.MaterialBindingAPI(subset.GetPrim()).ComputeBoundMaterial()
        if not material:
            continue
        path = str(material.GetPath())
        if path not in paths:
            paths.append(path)
        faces = np.asarray(subset.GetIndicesAttr().Get(time) or [], np.int64)
        faces = faces[(faces >= 0) & (faces < n_faces)]
        face_material[faces] = paths.index(path)
    if not paths:
        return [], None
    tri_material = face_material[polygon]
    if isinstance(solid, MeshSolid):
        return paths, lambda points, triangles: tri_material[np.asarray(triangles, np.int64)]
    locate = surface_locator(mesh, solid)
    return paths, lambda points, planes: tri_material[locate(points, planes)[0]]


def _surface_functions(mesh, solid, smooth, normal_fn, lin, offset):
    """(surface normals or None, surface texture coordinates or None) of the source in the root
    frame, where x_root = x_prim @ lin + offset."""
    corner_st = mesh.metadata.get("corner_st")
    locate = surface_locator(mesh, solid) if (smooth and normal_fn is None) or corner_st is not None else None
    if not smooth:
        normals = None
    elif normal_fn is None:  # a smooth Mesh: interpolate its vertex normals
        normals = interpolated_normals(locate, mesh)
    else:  # a curved primitive: its exact normals, evaluated in its own frame
        inverse = np.linalg.inv(lin)

        def normals(points, face_normals, planes):
            local = (points - offset) @ inverse
            local_faces = face_normals @ lin.T  # normals turn with the inverse transpose: back with lin^T
            local_faces /= np.linalg.norm(local_faces, axis=1)[:, None]
            n = normal_fn(local, local_faces) @ inverse.T
            return n / np.linalg.norm(n, axis=1)[:, None]

    st = interpolated_st(locate, corner_st) if corner_st is not None else None
    return normals, st


def _is_similarity(lin: np.ndarray, tol: float = 1e-9) -> bool:
    """True when ``lin`` (3, 3) is a rotation (or mirror) times a uniform scale: no shear, no
    non-uniform scale."""
    gram = lin @ lin.T
    s2 = np.trace(gram) / 3.0
    return s2 > 0 and np.allclose(gram, s2 * np.eye(3), atol=tol * s2)


def _bound_materials(prim):
    """(physics material path or None, all-purpose material path or None) bound to the prim."""
    from pxr import UsdPhysics, UsdShade

    api = UsdShade.MaterialBindingAPI(prim)
    phys, _ = api.ComputeBoundMaterial("physics")
    render, _ = api.ComputeBoundMaterial()
    phys_path = str(phys.GetPath()) if phys and phys.GetPrim().HasAPI(UsdPhysics.MaterialAPI) else None
    render_path = str(render.GetPath()) if render else None
    return phys_path, render_path


def _source_density(prim, physics_material: str | None, volume: float, stage, time) -> float | None:
    """Density in stage units from the source's MassAPI (mass / volume, else density: UsdPhysics
    gives an authored mass precedence over an authored density), else its physics material's
    density, else None."""
    from pxr import UsdPhysics

    if prim.HasAPI(UsdPhysics.MassAPI):
        api = UsdPhysics.MassAPI(prim)
        m = api.GetMassAttr().Get(time)
        if m is not None and np.isfinite(m) and m > 0:
            return float(m) / volume
        d = api.GetDensityAttr().Get(time)
        if d is not None and np.isfinite(d) and d > 0:
            return float(d)
    if physics_material:
        mat = UsdPhysics.MaterialAPI(stage.GetPrimAtPath(physics_material))
        d = mat.GetDensityAttr().Get(time)
        if d is not None and np.isfinite(d) and d > 0:
            return float(d)
    return None
