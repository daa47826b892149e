"""The shard stage: one Mesh prim per shard with UsdPhysics rigid-body, collision and mass data.

Written through ``Sdf`` prim and attribute specs inside one ``Sdf.ChangeBlock`` (faster than
``UsdGeom`` calls), into an anonymous layer that is exported to a temporary file and moved into
place, so a failed build leaves no partial output.

Layout (``Name`` is the source prim's name, ``Parent`` its parent):

    over Parent (variants = {fracture = "fractured"})   # switch intact / fractured in one selection
        variantSet "fracture": "fractured" hides the source from rendering and physics,
                               "intact" deactivates the fracture root
        def Xform "Name_fractured" (UsdFractureAPI)      # seed, count, method, source prim and volume
            def Scope "Looks" { def Material "Interior" }   # only when no material is given
            def Mesh "Shard_0000" (PhysicsRigidBodyAPI, PhysicsCollisionAPI,
                                    PhysicsMeshCollisionAPI, PhysicsMassAPI)
                GeomSubset "surface", "interior"       # source faces / cut faces, materialBind

A convex shard's collider is its hull (``convexHull``). A shard cut from a non-convex mesh that is
not convex itself says ``convexDecomposition`` and carries its decomposition explicitly
(``UsdFractureHullsAPI``: ``usdfracture:hulls:points`` and ``usdfracture:hulls:counts``), so every reader
of the schema collides with the same hulls; other engines decompose the mesh themselves.

Shard points are stored in the fracture root's frame (the source prim's parent), not re-centred on
each shard: a vertex shared by two shards is then the same float32 number in both, so the stored
crack width is exactly 0. Mass properties are computed from the float32 points actually stored.
"""
from __future__ import annotations

import os
import tempfile

import numpy as np

from .errors import InputError
from .mass import principal_axes
from .polygons import polygon_of_slot, unit_normals
from .rotations import quaternion
from .shards import Fracture
from .source import DEFAULT_DENSITY_SI, Source

OUTPUT_EXTENSIONS = (".usda", ".usdc", ".usd", ".usdz")
INTERIOR_COLOR = (0.55, 0.5, 0.45)


def stage_density(source: Source, density_si: float | None) -> float:
    """Density in the stage's units (mass units per cubed distance unit)."""
    if density_si is not None:
        if not np.isfinite(density_si) or density_si <= 0:
            raise InputError(f"--density must be a positive number of kg/m^3, got {density_si}")
        return density_si * source.meters_per_unit**3 / source.kilograms_per_unit
    if source.density is not None:
        return source.density
    return DEFAULT_DENSITY_SI * source.meters_per_unit**3 / source.kilograms_per_unit


def check_output_path(source_path: str, out: str) -> str:
    """Validate the output path: a USD extension, not the source, in a writable directory."""
    if os.path.isdir(out):
        raise InputError(f"-o {out}: is a directory; give a file name ending in one of {', '.join(OUTPUT_EXTENSIONS)}")
    ext = os.path.splitext(out)[1].lower()
    if ext not in OUTPUT_EXTENSIONS:
        raise InputError(f"-o {out}: the output must end in one of {', '.join(OUTPUT_EXTENSIONS)}")
    if os.path.abspath(out) == os.path.abspath(source_path) or (
        os.path.exists(out) and os.path.samefile(out, source_path)
    ):
        raise InputError(f"-o {out}: the output would overwrite the source; choose another path")
    folder = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(folder):
        raise InputError(f"-o {out}: the directory {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise InputError(f"-o {out}: the directory {folder} is not writable")
    return out


def default_output_path(source_path: str, ext: str = ".usda") -> str:
    """``cube.usda`` -> ``cube.fractured.usda`` next to the source."""
    stem = os.path.splitext(source_path)[0]
    return f"{stem}.fractured{ext}"


def shard_arrays(fr: Fracture, source: Source):
    """Per-shard mesh data for all shards at once, as flat arrays sliced by shard.

    Returns a dict with float32 ``points`` (nv, 3) shared, per incidence (a face as seen by one
    shard) ``normal`` (m, 3) and ``is_cut`` (m,), per face-vertex slot ``normal`` and ``st``, and the
    mass properties computed from the float32 points.
    """
    faces = fr.faces
    v64 = fr.vertices
    v32 = v64.astype(np.float32)
    stored = v32.astype(np.float64)
    slot_inc = polygon_of_slot(faces.offsets)
    face_normal = unit_normals(v64, faces.offsets, faces.vertex_ids)  # outward for its shard
    is_cut = faces.is_cut
    slot_normal = face_normal[slot_inc]
    surface_slot = ~is_cut[slot_inc]
    if source.smooth and surface_slot.any():
        slot_normal[surface_slot] = source.surface_normals(
            v64[faces.vertex_ids[surface_slot]], slot_normal[surface_slot], faces.surface_id[slot_inc[surface_slot]]
        )
    # cut faces: box-projected texture coordinates (drop the normal's dominant axis, scale by the
    # solid's size); source faces keep the source's own where it has them
    lo, hi = fr.solid.bounds
    size = float(np.max(hi - lo))
    axis = np.argmax(np.abs(face_normal), axis=1)[slot_inc]
    uv_axes = np.array([[1, 2], [0, 2], [0, 1]])[axis]
    local = (v64[faces.vertex_ids] - lo) / size
    st = np.take_along_axis(local, uv_axes, axis=1)
    if source.has_st and surface_slot.any():  # the source's own texture coordinates on its surface
        st[surface_slot] = source.surface_st(v64[faces.vertex_ids[surface_slot]],
                                             faces.surface_id[slot_inc[surface_slot]])
    vol, com, inertia = fr.mass_properties(stored)
    return dict(points32=v32, slot_normal=slot_normal.astype(np.float32), st=st.astype(np.float32),
                is_cut=is_cut, volume=vol, com=com, inertia_unit=inertia)


def write_stage(source: Source, fr: Fracture, out: str, *, density_si: float | None = None,
                flatten: bool = False, interior_material: str | None = None, root_name: str | None = None,
                bonds=None, strength=None, progress=None) -> dict:
    """Write the fractured stage to ``out`` (.usda/.usdc/.usdz) and return a summary dict.

    bonds: a ``bonds.Bonds`` to glue the shards with (``PhysicsFixedJoint`` per bond), breaking
    at the ``bonds.Strength`` ``strength`` (Pa); None writes loose shards."""
    from pxr import Sdf

    check_output_path(source.path, out)
    density = stage_density(source, density_si)
    if interior_material is not None:
        mat = source.stage.GetPrimAtPath(interior_material) if Sdf.Path.IsValidPathString(interior_material) else None
        if not mat or mat.GetTypeName() != "Material":
            raise InputError(f"--interior-material {interior_material}: no Material prim at that path in the source")
    arrays = shard_arrays(fr, source)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    ext = os.path.splitext(out)[1].lower()
    self_contained = flatten or ext == ".usdz" or source.is_mesh_file
    if source.is_mesh_file:
        Sdf.CopySpec(source.stage.GetRootLayer(), "/World", layer, "/World")
    elif self_contained:  # resolved now and flattened away on save
        layer.subLayerPaths.append(os.path.abspath(source.path))
    else:
        rel = os.path.relpath(os.path.abspath(source.path), os.path.dirname(os.path.abspath(out)))
        layer.subLayerPaths.append(rel.replace(os.sep, "/"))
    _author_metadata(layer, source)
    parent = Sdf.Path(source.parent_path)
    name = root_name or f"{Sdf.Path(source.prim_path).name}_fractured"
    root = parent.AppendChild(name)
    if source.stage.GetPrimAtPath(root):
        raise InputError(f"{source.path}: {root} already exists; the source seems fractured already")
    with Sdf.ChangeBlock():
        _author_variants(layer, source, parent, root)
        interior = Sdf.Path(interior_material) if interior_material else root.AppendPath("Looks/Interior")
        _author_root(layer, source, fr, root, density, arrays)
        if not interior_material:
            _author_interior_material(layer, interior)
        _author_shards(layer, source, fr, root, density, arrays, interior, progress)
        if bonds is not None and len(bonds):
            _author_bonds(layer, source, root, len(fr), bonds, strength)
    save_layer(layer, out, self_contained)
    return dict(out=out, shards=len(fr), volume=float(arrays["volume"].sum()), density=density,
                mass=float(arrays["volume"].sum() * density), root=str(root))


def _author_metadata(layer, source: Source) -> None:
    """defaultPrim, upAxis, metersPerUnit and kilogramsPerUnit, authored explicitly."""
    from pxr import Sdf

    default = source.stage.GetDefaultPrim()
    layer.defaultPrim = default.GetName() if default else Sdf.Path(source.prim_path).GetPrefixes()[0].name
    root = layer.pseudoRoot
    root.SetInfo("upAxis", source.up_axis)
    root.SetInfo("metersPerUnit", source.meters_per_unit)
    root.SetInfo("kilogramsPerUnit", source.kilograms_per_unit)
    layer.documentation = "Fractured by usdfracture"


def _attr(spec, name, type_name, value, *, uniform=False, custom=False, interpolation=None):
    from pxr import Sdf

    variability = Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying
    a = Sdf.AttributeSpec(spec, name, type_name, variability, custom)
    a.default = value
    if interpolation:
        a.SetInfo("interpolation", interpolation)
    return a


def _rel(spec, name, target):
    from pxr import Sdf

    r = Sdf.RelationshipSpec(spec, name, False)
    r.targetPathList.explicitItems = [Sdf.Path(target)]
    return r


def _api_schemas(spec, names):
    from pxr import Sdf

    spec.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=list(names)))


def _author_variants(layer, source: Source, parent, root) -> None:
    """A ``fracture`` variant set on the parent: "fractured" (default) or "intact"."""
    from pxr import Sdf

    parent_spec = Sdf.CreatePrimInLayer(layer, parent)
    if parent_spec.specifier != Sdf.SpecifierDef:
        parent_spec.specifier = Sdf.SpecifierOver
    vset = Sdf.VariantSetSpec(parent_spec, "fracture")
    parent_spec.variantSetNameList.prependedItems = ["fracture"]
    parent_spec.variantSelections["fracture"] = "fractured"
    fractured = Sdf.VariantSpec(vset, "fractured")
    intact = Sdf.VariantSpec(vset, "intact")
    src_name = Sdf.Path(source.prim_path).name
    hidden = Sdf.PrimSpec(fractured.primSpec, src_name, Sdf.SpecifierOver)
    _attr(hidden, "visibility", Sdf.ValueTypeNames.Token, "invisible", uniform=False)
    if source.has_collision:
        _attr(hidden, "physics:collisionEnabled", Sdf.ValueTypeNames.Bool, False)
    if source.has_rigid_body:
        _attr(hidden, "physics:rigidBodyEnabled", Sdf.ValueTypeNames.Bool, False)
    off = Sdf.PrimSpec(intact.primSpec, root.name, Sdf.SpecifierOver)
    off.active = False


def _author_root(layer, source: Source, fr: Fracture, root, density: float, arrays) -> None:
    from pxr import Sdf

    spec = Sdf.PrimSpec(layer.GetPrimAtPath(root.GetParentPath()), root.name, Sdf.SpecifierDef, "Xform")
    _api_schemas(spec, ["UsdFractureAPI"])
    T = Sdf.ValueTypeNames
    _attr(spec, "usdfracture:seed", T.Int, int(fr.seed) if fr.seed is not None else 0)
    _attr(spec, "usdfracture:count", T.Int, len(fr.sites))
    _attr(spec, "usdfracture:shardCount", T.Int, len(fr))
    _attr(spec, "usdfracture:method", T.Token, fr.method)
    _rel(spec, "usdfracture:sourcePrim", source.prim_path)
    _attr(spec, "usdfracture:sourceVolume", T.Double, float(fr.solid.volume))
    _attr(spec, "usdfracture:chordError", T.Double, float(source.chord_error))
    _attr(spec, "usdfracture:density", T.Double, float(density))
    if source.time is not None:
        _attr(spec, "usdfracture:timeCode", T.Double, float(source.time))
    _author_root_frame(spec, source.frame)


def _author_root_frame(spec, frame) -> None:
    """The root's place in its parent (``source.RootFrame``): a translate to the solid's centre and
    the parent's uniform scale (or mirror) taken out, or the transform stack reset."""
    from pxr import Gf, Sdf

    T = Sdf.ValueTypeNames
    order = ["!resetXformStack!"] if frame.reset else []
    _attr(spec, "xformOp:translate", T.Double3, Gf.Vec3d(*map(float, frame.translate)))
    order.append("xformOp:translate")
    if frame.scale != 1.0:
        _attr(spec, "xformOp:scale", T.Double3, Gf.Vec3d(*[float(frame.scale)] * 3))
        order.append("xformOp:scale")
    _attr(spec, "xformOpOrder", T.TokenArray, order, uniform=True)


def _author_interior_material(layer, path) -> None:
    """One UsdPreviewSurface material for all cut faces (shared, never copied per shard)."""
    from pxr import Sdf

    T = Sdf.ValueTypeNames
    looks = Sdf.CreatePrimInLayer(layer, path.GetParentPath())
    looks.specifier, looks.typeName = Sdf.SpecifierDef, "Scope"
    mat = Sdf.PrimSpec(looks, path.name, Sdf.SpecifierDef, "Material")
    shader = Sdf.PrimSpec(mat, "PreviewSurface", Sdf.SpecifierDef, "Shader")
    _attr(shader, "info:id", T.Token, "UsdPreviewSurface", uniform=True)
    _attr(shader, "inputs:diffuseColor", T.Color3f, INTERIOR_COLOR)
    _attr(shader, "inputs:roughness", T.Float, 0.9)
    out = _attr(shader, "outputs:surface", T.Token, None)
    out.ClearDefaultValue()
    surf = _attr(mat, "outputs:surface", T.Token, None)
    surf.ClearDefaultValue()
    surf.connectionPathList.explicitItems = [shader.path.AppendProperty("outputs:surface")]


def _author_shards(layer, source: Source, fr: Fracture, root, density: float, arrays, interior, progress) -> None:
    """One Mesh spec per shard. The hot loop: every per-shard array is cut from flat arrays made
    once, and each attribute is one ``Sdf.AttributeSpec`` with its default."""
    from pxr import Gf, Sdf, Vt

    T = Sdf.ValueTypeNames
    faces = fr.faces
    sv = fr.shard_vertices
    root_spec = layer.GetPrimAtPath(root)
    inertia = arrays["inertia_unit"] * density
    moments, axes = principal_axes(inertia)
    check_float32("shard masses", arrays["volume"] * density, "--density (or the stage's metersPerUnit)")
    check_float32("shard inertia", moments, "--density (or the stage's metersPerUnit)", positive=False)
    quats = quaternion(axes).tolist()
    mass = (arrays["volume"] * density).tolist()
    com = arrays["com"].tolist()
    moments = moments.tolist()
    offsets = faces.offsets
    shard_start = faces.shard_start
    point_start = sv.start
    is_cut = arrays["is_cut"]
    points = arrays["points32"][sv.vertex_ids]
    counts = faces.sizes.astype(np.int32)
    indices = sv.face_indices.astype(np.int32)
    normals, st = arrays["slot_normal"], arrays["st"]
    extents = np.stack([np.minimum.reduceat(points, point_start[:-1]), np.maximum.reduceat(points, point_start[:-1])], 1)
    apis = ["PhysicsRigidBodyAPI", "PhysicsCollisionAPI", "PhysicsMeshCollisionAPI", "PhysicsMassAPI",
            "MaterialBindingAPI"]
    api_list = Sdf.TokenListOp.Create(prependedItems=apis)
    hull_api_list = Sdf.TokenListOp.Create(prependedItems=apis + ["UsdFractureHullsAPI"])
    convex = fr.convex
    interior_targets = [Sdf.Path(interior)]
    physics_targets = [Sdf.Path(source.physics_material)] if source.physics_material else None
    surface_material = source.render_material
    # a shard whose faces are all of one kind binds its material on the mesh; a mixed shard gets
    # the surface / interior GeomSubsets (a materialBind partition)
    cut_count = np.add.reduceat(is_cut.astype(np.int64), shard_start[:-1]) if len(shard_start) > 1 else []
    face_total = np.diff(shard_start)
    AttributeSpec, RelationshipSpec, PrimSpec = Sdf.AttributeSpec, Sdf.RelationshipSpec, Sdf.PrimSpec
    uniform = Sdf.VariabilityUniform
    vec3 = Vt.Vec3fArray.FromNumpy
    ints = Vt.IntArray.FromNumpy
    n = len(fr)

    def attr(spec, name, type_name, value, variability=Sdf.VariabilityVarying):
        AttributeSpec(spec, name, type_name, variability).default = value

    def rel(spec, name, targets):
        RelationshipSpec(spec, name, False).targetPathList.explicitItems = targets

    for i in range(n):
        f0, f1 = shard_start[i], shard_start[i + 1]
        s0, s1 = offsets[f0], offsets[f1]
        pts = points[point_start[i] : point_start[i + 1]]
        spec = PrimSpec(root_spec, shard_name(i, n), Sdf.SpecifierDef, "Mesh")
        spec.SetInfo("apiSchemas", api_list)
        attr(spec, "points", T.Point3fArray, vec3(pts))
        attr(spec, "faceVertexCounts", T.IntArray, ints(counts[f0:f1]))
        attr(spec, "faceVertexIndices", T.IntArray, ints(indices[s0:s1]))
        attr(spec, "extent", T.Float3Array, vec3(extents[i]))
        attr(spec, "subdivisionScheme", T.Token, "none", uniform)
        normal_attr = AttributeSpec(spec, "primvars:normals", T.Normal3fArray)
        normal_attr.default = vec3(normals[s0:s1])
        normal_attr.SetInfo("interpolation", "faceVarying")
        st_attr = AttributeSpec(spec, "primvars:st", T.TexCoord2fArray)
        st_attr.default = Vt.Vec2fArray.FromNumpy(st[s0:s1])
        st_attr.SetInfo("interpolation", "faceVarying")
        if convex[i]:
            attr(spec, "physics:approximation", T.Token, "convexHull", uniform)
        else:
            spec.SetInfo("apiSchemas", hull_api_list)
            attr(spec, "physics:approximation", T.Token, "convexDecomposition", uniform)
            hulls = fr.collision_hulls(i)
            attr(spec, "usdfracture:hulls:points", T.Point3fArray, vec3(np.vstack(hulls).astype(np.float32)))
            attr(spec, "usdfracture:hulls:counts", T.IntArray, ints(np.array([len(h) for h in hulls], np.int32)))
        attr(spec, "physics:mass", T.Float, mass[i])
        attr(spec, "physics:centerOfMass", T.Point3f, Gf.Vec3f(*com[i]))
        attr(spec, "physics:diagonalInertia", T.Float3, Gf.Vec3f(*moments[i]))
        attr(spec, "physics:principalAxes", T.Quatf, Gf.Quatf(*quats[i]))
        if physics_targets:
            rel(spec, "material:binding:physics", physics_targets)
        n_cut = int(cut_count[i])
        if n_cut == face_total[i]:
            rel(spec, "material:binding", interior_targets)
        elif n_cut == 0:
            if surface_material is not None:
                rel(spec, "material:binding", [Sdf.Path(surface_material)])
        else:
            _author_subsets(spec, is_cut[f0:f1], interior, surface_material)
        if progress is not None:
            progress(i + 1, n)


def check_float32(what: str, values: np.ndarray, option: str, *, positive: bool = True) -> None:
    """Refuse values a float32 attribute cannot hold (inf, or 0 for a positive quantity), naming
    the option that made them."""
    stored = np.asarray(values, dtype=np.float64).astype(np.float32)
    bad = ~np.isfinite(stored) | ((stored <= 0) if positive else (stored < 0))
    if bad.any():
        raise InputError(f"{what} do not fit a float32 attribute (first: {float(np.asarray(values).ravel()[bad.ravel()][0]):g} "
                         f"in stage units); check {option}")


def shard_name(i: int, n: int) -> str:
    """``Shard_0007``: zero-padded to at least 4 digits, to the width of the largest index."""
    return f"Shard_{i:0{max(4, len(str(n - 1)))}d}"


def _author_bonds(layer, source: Source, root, n_shards: int, bonds, strength) -> None:
    """A ``Bonds`` scope under the fracture root: the bond table (``UsdFractureBondsAPI``) and one
    ``PhysicsFixedJoint`` per bond, at the shared face's centroid in both bodies' frames (the
    shards have no transform of their own, so both are the centroid). breakForce / breakTorque are
    ``Bonds.break_limits`` in stage units (F_stage = F_N / (kilogramsPerUnit * metersPerUnit))."""
    from pxr import Gf, Sdf, Vt

    T = Sdf.ValueTypeNames
    force, torque = bonds.break_limits(strength.in_stage_units(source.meters_per_unit, source.kilograms_per_unit))
    check_float32("bond break forces", force, "--strength / --shear-strength")
    check_float32("bond break torques", torque, "--strength / --shear-strength")
    force, torque = force.tolist(), torque.tolist()
    scope = Sdf.PrimSpec(layer.GetPrimAtPath(root), "Bonds", Sdf.SpecifierDef, "Scope")
    _api_schemas(scope, ["UsdFractureBondsAPI"])
    f32 = lambda a: np.ascontiguousarray(a, dtype=np.float32)  # noqa: E731
    shard_paths = [root.AppendChild(shard_name(i, n_shards)) for i in range(n_shards)]
    _attr(scope, "usdfracture:bonds:shards", T.Int2Array, Vt.Vec2iArray.FromNumpy(bonds.pairs.astype(np.int32)))
    Sdf.RelationshipSpec(scope, "usdfracture:bonds:bodies", False).targetPathList.explicitItems = shard_paths
    _attr(scope, "usdfracture:bonds:area", T.FloatArray, Vt.FloatArray.FromNumpy(f32(bonds.area)))
    _attr(scope, "usdfracture:bonds:centroid", T.Point3fArray, Vt.Vec3fArray.FromNumpy(f32(bonds.centroid)))
    _attr(scope, "usdfracture:bonds:normal", T.Normal3fArray, Vt.Vec3fArray.FromNumpy(f32(bonds.normal)))
    _attr(scope, "usdfracture:bonds:axis", T.Vector3fArray, Vt.Vec3fArray.FromNumpy(f32(bonds.axis)))
    _attr(scope, "usdfracture:bonds:secondMoments", T.Float3Array, Vt.Vec3fArray.FromNumpy(f32(bonds.second_moments)))
    _attr(scope, "usdfracture:bonds:sectionModuli", T.Float3Array, Vt.Vec3fArray.FromNumpy(f32(bonds.section_moduli)))
    _attr(scope, "usdfracture:bonds:length", T.FloatArray, Vt.FloatArray.FromNumpy(f32(bonds.length)))
    _attr(scope, "usdfracture:bonds:tensileStrength", T.Double, float(strength.tensile))
    _attr(scope, "usdfracture:bonds:compressiveStrength", T.Double, float(strength.compressive))
    _attr(scope, "usdfracture:bonds:shearStrength", T.Double, float(strength.shear))
    centroid = bonds.centroid.tolist()
    width = max(5, len(str(len(bonds) - 1)))
    AttributeSpec, RelationshipSpec, PrimSpec = Sdf.AttributeSpec, Sdf.RelationshipSpec, Sdf.PrimSpec
    uniform = Sdf.VariabilityUniform
    for k, (a, b) in enumerate(bonds.pairs.tolist()):
        spec = PrimSpec(scope, f"Bond_{k:0{width}d}", Sdf.SpecifierDef, "PhysicsFixedJoint")
        RelationshipSpec(spec, "physics:body0", False).targetPathList.explicitItems = [shard_paths[a]]
        RelationshipSpec(spec, "physics:body1", False).targetPathList.explicitItems = [shard_paths[b]]
        at = Gf.Vec3f(*centroid[k])
        AttributeSpec(spec, "physics:localPos0", T.Point3f).default = at
        AttributeSpec(spec, "physics:localPos1", T.Point3f).default = at
        AttributeSpec(spec, "physics:breakForce", T.Float).default = force[k]
        AttributeSpec(spec, "physics:breakTorque", T.Float).default = torque[k]
        AttributeSpec(spec, "physics:excludeFromArticulation", T.Bool, uniform).default = True


def _author_subsets(spec, cut: np.ndarray, interior, surface_material) -> None:
    """GeomSubsets "surface" (source faces) and "interior" (cut faces), a materialBind partition."""
    from pxr import Sdf, Vt

    T = Sdf.ValueTypeNames
    _attr(spec, "subsetFamily:materialBind:familyType", T.Token, "partition", uniform=True)
    for name, mask, material in (("surface", ~cut, surface_material), ("interior", cut, interior)):
        idx = np.flatnonzero(mask).astype(np.int32)
        if len(idx) == 0:
            continue
        sub = Sdf.PrimSpec(spec, name, Sdf.SpecifierDef, "GeomSubset")
        _attr(sub, "familyName", T.Token, "materialBind", uniform=True)
        _attr(sub, "indices", T.IntArray, Vt.IntArray.FromNumpy(idx))
        if material is not None:
            _api_schemas(sub, ["MaterialBindingAPI"])
            _rel(sub, "material:binding", material)


TEMP_PREFIX = ".usdfracture-"  #: temporary folders beside an output: ``.usdfracture-<pid>-<random>``


def save_layer(layer, out: str, self_contained: bool = False) -> None:
    """Export atomically: into a temporary folder beside ``out``, then rename over it (a failed or
    interrupted save leaves the old output as it was, and no temporary folder: what a killed run
    left is removed by the next save into that folder). ``self_contained``: flatten the layer stack
    into one layer, and for ``.usdz`` package it; both byte for byte the same on every run."""
    import shutil

    folder = os.path.dirname(os.path.abspath(out))
    base, ext = os.path.splitext(os.path.basename(out))
    remove_stale_temporaries(folder)
    if self_contained and layer.subLayerPaths:
        layer = _canonical(_flattened(layer))
    try:
        tmp_dir = tempfile.mkdtemp(prefix=f"{TEMP_PREFIX}{os.getpid()}-", dir=folder)
    except OSError as e:
        raise InputError(f"-o {out}: cannot write in {folder} ({e.strerror})") from None
    try:
        target = os.path.join(tmp_dir, base + ext)
        if ext.lower() == ".usdz":
            _package(layer, os.path.join(tmp_dir, f"{base}.usdc"), target, out)
        elif not layer.Export(target):
            raise InputError(f"-o {out}: could not write the layer")
        os.replace(target, out)
    finally:
        shutil.rmtree(tmp_dir, ignore_errors=True)


def _flattened(layer):
    from pxr import Usd, UsdUtils

    return UsdUtils.FlattenLayerStack(Usd.Stage.Open(layer))


def _canonical(layer):
    """The same layer rebuilt from its text: its specs in text order, so the crate file it writes
    is the same bytes on every run (a flattened layer's insertion order is not)."""
    from pxr import Sdf

    text = layer.ExportToString()
    out = Sdf.Layer.CreateAnonymous(".usda")
    out.ImportFromString(text)
    return out


ZIP_TIME = 315532800  #: 1980-01-01, the zip format's first date: the packaged layer's fixed file time


def _package(layer, inner: str, target: str, out: str) -> None:
    """A ``.usdz`` of the one layer: written as crate, its file time fixed (zip entries carry it)."""
    from pxr import UsdUtils

    if not layer.Export(inner):
        raise InputError(f"-o {out}: could not write the layer")
    os.utime(inner, (ZIP_TIME, ZIP_TIME))
    if not UsdUtils.CreateNewUsdzPackage(inner, target):
        raise InputError(f"-o {out}: could not write the usdz package")


def remove_stale_temporaries(folder: str) -> None:
    """Remove the temporary folders of saves into ``folder`` whose process is gone (killed mid-save)."""
    import shutil

    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in names:
        if not name.startswith(TEMP_PREFIX):
            continue
        pid = name[len(TEMP_PREFIX):].split("-", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(os.path.join(folder, name), ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
