"""The shard stage: one Mesh prim per shard with UsdPhysics rigid-body, collision and mass data.

Written through ``Sdf`` prim and attribute specs inside one ``Sdf.ChangeBlock`` (faster than
``UsdGeom`` calls) into a layer that is saved atomically (``save``). Crate (``.usdc``) unless the
output asks for text; the bonds' joints go to a text layer of their own beside it (``bondlayer``).

Layout (``Name`` is the source prim's name, ``Parent`` its parent):

    over Parent (kind, variants = {fracture = "fractured"})   # one selection: intact or fractured
        variantSet "fracture": "fractured" deactivates the source, "intact" the fracture root
        def Xform "Name_fractured" (UsdFractureAPI)  # seed, count, method, source prim and volume
            def Scope "Looks" { Interior, Surface }  # only the ones the source does not give
            def Mesh "Shard_0000" (PhysicsRigidBodyAPI, PhysicsCollisionAPI,
                                    PhysicsMeshCollisionAPI, PhysicsMassAPI, MaterialBindingAPI)
                GeomSubset "interior"                # the cut faces, bound to the interior material
            def Scope "Bonds" (UsdFractureBondsAPI)  # the bond table; the joints: <out>.bonds.usda

With several patterns (``variants``) the root holds a variant set ``pattern`` whose variants each
hold their shards, bonds and the pattern's own attributes (seed, count).

A convex shard's collider is its hull (``convexHull``). A shard cut from a non-convex mesh that is
not convex itself says ``convexDecomposition`` and carries its decomposition explicitly
(``UsdFractureHullsAPI``), so every reader of the schema collides with the same hulls.

Shard points are stored in the fracture root's frame (``source.RootFrame``: the solid's centre,
no scale), not re-centred on each shard: a vertex shared by two shards is then the same float32
number in both, so the stored crack width is exactly 0. Mass properties are computed from the
float32 points actually stored.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .mass import principal_axes
from .meshdata import mesh_data
from .rotations import quaternion
from .save import save_layer
from .shards import Fracture
from .source import DEFAULT_DENSITY_SI, Source

OUTPUT_EXTENSIONS = (".usdc", ".usda", ".usd", ".usdz")
INTERIOR_COLOR = (0.55, 0.5, 0.45)
SURFACE_COLOR = (0.7, 0.7, 0.7)
PATTERN_SET = "pattern"  #: the root's variant set when a build writes several patterns


@dataclass(frozen=True)
class Pattern:
    """One fracture pattern to write: the fracture, its bonds (None: loose shards) and the glue's
    ``bonds.Strength``; name: its variant's name when the stage holds several patterns."""

    fracture: Fracture
    bonds: object = None
    strength: object = None
    name: str | None = None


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


def default_output_path(source_path: str, ext: str = ".usdc") -> str:
    """``cube.usda`` -> ``cube.fractured.usdc`` next to the source (crate: text only when asked)."""
    stem = os.path.splitext(source_path)[0]
    return f"{stem}.fractured{ext}"


def bonds_layer_name(out: str) -> str:
    """``cube.fractured.usdc`` -> ``cube.fractured.bonds.usda``: the joints' layer beside it."""
    return os.path.splitext(os.path.basename(out))[0] + ".bonds.usda"


def write_stage(source: Source, patterns: list, out: str, *, density_si: float | None = None, flatten: bool = False,
                interior_material: str | None = None, root_name: str | None = None, progress=None,
                record: dict | None = None) -> dict:
    """Write the fractured stage to ``out`` (.usdc/.usda/.usd/.usdz) and return a summary dict.

    patterns: ``Pattern`` list (one, or several written as the variants of ``PATTERN_SET``).
    record: build options to keep on the root (``usdfracture:options``, JSON), or None."""
    from pxr import Sdf

    check_output_path(source.path, out)
    density = stage_density(source, density_si)
    if interior_material is not None:
        mat = source.stage.GetPrimAtPath(interior_material) if Sdf.Path.IsValidPathString(interior_material) else None
        if not mat or mat.GetTypeName() != "Material":
            raise InputError(f"--interior-material {interior_material}: no Material prim at that path in the source")
    ext = os.path.splitext(out)[1].lower()
    self_contained = flatten or ext == ".usdz"
    layer = Sdf.Layer.CreateAnonymous(".usda")
    glued = any(p.bonds is not None and len(p.bonds) for p in patterns)
    bonds_name = bonds_layer_name(out) if glued else None
    if bonds_name:
        layer.subLayerPaths.append(bonds_name)
    if source.is_mesh_file:  # no layer to refer to: the source mesh goes into the output
        Sdf.CopySpec(source.stage.GetRootLayer(), "/World", layer, "/World")
    elif self_contained:  # resolved now and flattened away on save
        layer.subLayerPaths.append(os.path.abspath(source.path))
    else:
        rel = os.path.relpath(os.path.abspath(source.path), os.path.dirname(os.path.abspath(out)))
        layer.subLayerPaths.append(rel.replace(os.sep, "/"))
    _author_metadata(layer, source)
    parent = Sdf.Path(source.parent_path)
    root = parent.AppendChild(root_name or f"{Sdf.Path(source.prim_path).name}_fractured")
    if source.stage.GetPrimAtPath(root):
        raise InputError(f"{source.path}: {root} already exists; the source seems fractured already")
    arrays = [mesh_data(p.fracture, source) for p in patterns]
    blocks = []
    with Sdf.ChangeBlock():
        _author_variants(layer, source, parent, root)
        _author_kind(layer, source)
        root_spec = _author_root(layer, source, root, density, record)
        looks = root.AppendChild("Looks")
        interior = Sdf.Path(interior_material) if interior_material else _author_material(layer, looks, "Interior",
                                                                                             INTERIOR_COLOR)
        surface = Sdf.Path(source.render_material) if source.render_material else _author_material(
            layer, looks, "Surface", SURFACE_COLOR)
        several = len(patterns) > 1
        if several:
            vset = Sdf.VariantSetSpec(root_spec, PATTERN_SET)
            root_spec.variantSetNameList.prependedItems = [PATTERN_SET]
            root_spec.variantSelections[PATTERN_SET] = patterns[0].name
        for pattern, data in zip(patterns, arrays):
            holder = Sdf.VariantSpec(vset, pattern.name).primSpec if several else root_spec
            _author_pattern_attrs(holder, pattern.fracture)
            _author_shards(holder, root, source, pattern.fracture, data, density, (interior, surface), progress)
            if pattern.bonds is not None and len(pattern.bonds):
                blocks.append(_author_bonds(holder, root, source, len(pattern.fracture), pattern.bonds,
                                            pattern.strength, pattern.name if several else None))
    sidecars = {}
    if bonds_name:
        from .bondlayer import joints_layer

        meta = {"defaultPrim": layer.defaultPrim, "metersPerUnit": source.meters_per_unit,
                "kilogramsPerUnit": source.kilograms_per_unit, "upAxis": source.up_axis}
        sidecars[bonds_name] = lambda: joints_layer(meta, str(root), blocks, PATTERN_SET if several else None)
    save_layer(layer, out, self_contained, sidecars)
    volume = float(arrays[0].volume.sum())
    return dict(out=out, shards=len(patterns[0].fracture), volume=volume, density=density, mass=volume * density,
                root=str(root), bonds_layer=None if self_contained else bonds_name,
                source_layer=None if self_contained or source.is_mesh_file else layer.subLayerPaths[-1])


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
    """A ``fracture`` variant set on the parent: "fractured" (default) deactivates the source (so
    clients that ignore visibility or physics flags, Blender and Newton among them, do not see it
    inside the shards), "intact" deactivates the fracture root."""
    from pxr import Sdf

    parent_spec = Sdf.CreatePrimInLayer(layer, parent)
    if parent_spec.specifier != Sdf.SpecifierDef:
        parent_spec.specifier = Sdf.SpecifierOver
    vset = Sdf.VariantSetSpec(parent_spec, "fracture")
    parent_spec.variantSetNameList.prependedItems = ["fracture"]
    parent_spec.variantSelections["fracture"] = "fractured"
    fractured = Sdf.VariantSpec(vset, "fractured")
    intact = Sdf.VariantSpec(vset, "intact")
    Sdf.PrimSpec(fractured.primSpec, Sdf.Path(source.prim_path).name, Sdf.SpecifierOver).active = False
    Sdf.PrimSpec(intact.primSpec, root.name, Sdf.SpecifierOver).active = False


def _author_kind(layer, source: Source) -> None:
    """The default prim as a model, as asset pipelines expect: ``component``, or ``assembly`` when
    models are below it; a kind the source authored is kept."""
    from pxr import Kind, Sdf, Usd

    default = source.stage.GetDefaultPrim()
    if not default or Usd.ModelAPI(default).GetKind():
        return
    below = any(Usd.ModelAPI(p).GetKind() for p in Usd.PrimRange(default) if p != default)
    spec = Sdf.CreatePrimInLayer(layer, default.GetPath())
    if spec.specifier != Sdf.SpecifierDef:
        spec.specifier = Sdf.SpecifierOver
    spec.SetInfo("kind", Kind.Tokens.assembly if below else Kind.Tokens.component)


def _author_root(layer, source: Source, root, density: float, record: dict | None):
    """The fracture root: what every pattern shares (source, volume, density, frame, options)."""
    import json

    from pxr import Sdf

    spec = Sdf.PrimSpec(layer.GetPrimAtPath(root.GetParentPath()), root.name, Sdf.SpecifierDef, "Xform")
    _api_schemas(spec, ["UsdFractureAPI"])
    T = Sdf.ValueTypeNames
    _rel(spec, "usdfracture:sourcePrim", source.prim_path)
    _attr(spec, "usdfracture:sourceVolume", T.Double, float(source.solid.volume))
    _attr(spec, "usdfracture:chordError", T.Double, float(source.chord_error))
    _attr(spec, "usdfracture:density", T.Double, float(density))
    if source.time is not None:
        _attr(spec, "usdfracture:timeCode", T.Double, float(source.time))
    if record is not None:
        _attr(spec, "usdfracture:options", T.String, json.dumps(record, sort_keys=True))
    _author_root_frame(spec, source.frame)
    return spec


def _author_pattern_attrs(spec, fr: Fracture) -> None:
    from pxr import Sdf

    T = Sdf.ValueTypeNames
    _attr(spec, "usdfracture:seed", T.Int, int(fr.seed) if fr.seed is not None else 0)
    _attr(spec, "usdfracture:count", T.Int, len(fr.sites))
    _attr(spec, "usdfracture:shardCount", T.Int, len(fr))
    _attr(spec, "usdfracture:method", T.Token, fr.method)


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


def _author_material(layer, looks, name: str, color) -> object:
    """One UsdPreviewSurface material under ``looks`` (shared by every shard, never copied)."""
    from pxr import Sdf

    T = Sdf.ValueTypeNames
    scope = layer.GetPrimAtPath(looks) or Sdf.CreatePrimInLayer(layer, looks)
    scope.specifier, scope.typeName = Sdf.SpecifierDef, "Scope"
    mat = Sdf.PrimSpec(scope, name, Sdf.SpecifierDef, "Material")
    shader = Sdf.PrimSpec(mat, "PreviewSurface", Sdf.SpecifierDef, "Shader")
    _attr(shader, "info:id", T.Token, "UsdPreviewSurface", uniform=True)
    _attr(shader, "inputs:diffuseColor", T.Color3f, color)
    _attr(shader, "inputs:roughness", T.Float, 0.9)
    out = _attr(shader, "outputs:surface", T.Token, None)
    out.ClearDefaultValue()
    surf = _attr(mat, "outputs:surface", T.Token, None)
    surf.ClearDefaultValue()
    surf.connectionPathList.explicitItems = [shader.path.AppendProperty("outputs:surface")]
    return mat.path


def check_float32(what: str, values: np.ndarray, option: str, *, positive: bool = True) -> None:
    """Refuse values a float32 attribute cannot hold (inf, or 0 for a positive quantity), naming
    the option that made them."""
    stored = np.asarray(values, dtype=np.float64).astype(np.float32)
    bad = ~np.isfinite(stored) | ((stored <= 0) if positive else (stored < 0))
    if bad.any():
        first = float(np.asarray(values, dtype=np.float64).ravel()[bad.ravel()][0])
        raise InputError(f"{what} do not fit a float32 attribute (first: {first:g} in stage units); check {option}")


def shard_name(i: int, n: int) -> str:
    """``Shard_0007``: zero-padded to at least 4 digits, to the width of the largest index."""
    return f"Shard_{i:0{max(4, len(str(n - 1)))}d}"


def _author_shards(holder, root, source: Source, fr: Fracture, data, density: float, materials, progress) -> None:
    """One Mesh spec per shard under ``holder`` (the root, or a pattern's variant). The hot loop:
    every per-shard array is cut from the flat ``meshdata.MeshData``, and each attribute is one
    ``Sdf.AttributeSpec`` with its default."""
    from pxr import Gf, Sdf, Vt

    T = Sdf.ValueTypeNames
    interior, surface = materials
    mass = data.volume * density
    moments, axes = principal_axes(data.inertia_unit * density)
    check_float32("shard masses", mass, "--density (or the stage's metersPerUnit)")
    check_float32("shard inertia", moments, "--density (or the stage's metersPerUnit)", positive=False)
    quats, mass, com, moments = quaternion(axes).tolist(), mass.tolist(), data.com.tolist(), moments.tolist()
    fs, ss, ps = data.face_start, data.slot_start, data.point_start
    nv, sv = data.normals, data.st
    cut_count = np.add.reduceat(data.is_cut.astype(np.int64), fs[:-1]) if len(fr) else []
    apis = ["PhysicsRigidBodyAPI", "PhysicsCollisionAPI", "PhysicsMeshCollisionAPI", "PhysicsMassAPI",
            "MaterialBindingAPI"]
    api_list = Sdf.TokenListOp.Create(prependedItems=apis)
    hull_api_list = Sdf.TokenListOp.Create(prependedItems=apis + ["UsdFractureHullsAPI"])
    convex = fr.convex
    targets = {"interior": [Sdf.Path(interior)], "surface": [Sdf.Path(surface)]}
    physics_targets = [Sdf.Path(source.physics_material)] if source.physics_material else None
    AttributeSpec, RelationshipSpec, PrimSpec = Sdf.AttributeSpec, Sdf.RelationshipSpec, Sdf.PrimSpec
    uniform = Sdf.VariabilityUniform
    vec3, vec2, ints = Vt.Vec3fArray.FromNumpy, Vt.Vec2fArray.FromNumpy, Vt.IntArray.FromNumpy
    n = len(fr)

    def attr(spec, name, type_name, value, variability=Sdf.VariabilityVarying):
        AttributeSpec(spec, name, type_name, variability).default = value

    def primvar(spec, name, type_name, values, interpolation, indices=None):
        a = AttributeSpec(spec, name, type_name)
        a.default = values
        a.SetInfo("interpolation", interpolation)
        if indices is not None:
            AttributeSpec(spec, name + ":indices", T.IntArray).default = ints(indices)

    for i in range(n):
        f0, f1 = fs[i], fs[i + 1]
        s0, s1 = ss[f0], ss[f1]
        spec = PrimSpec(holder, shard_name(i, n), Sdf.SpecifierDef, "Mesh")
        spec.SetInfo("apiSchemas", api_list)
        attr(spec, "points", T.Point3fArray, vec3(data.points[ps[i] : ps[i + 1]]))
        attr(spec, "faceVertexCounts", T.IntArray, ints(data.counts[f0:f1]))
        attr(spec, "faceVertexIndices", T.IntArray, ints(data.indices[s0:s1]))
        attr(spec, "extent", T.Float3Array, vec3(data.extents[i]))
        attr(spec, "subdivisionScheme", T.Token, "none", uniform)
        normals = vec3(nv.values[nv.value_start[i] : nv.value_start[i + 1]])
        if data.uniform_normals[i]:
            primvar(spec, "primvars:normals", T.Normal3fArray, normals, "uniform")
        else:
            primvar(spec, "primvars:normals", T.Normal3fArray, normals, "faceVarying", nv.indices[s0:s1])
        primvar(spec, "primvars:st", T.TexCoord2fArray, vec2(sv.values[sv.value_start[i] : sv.value_start[i + 1]]),
                "faceVarying", sv.indices[s0:s1])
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
            RelationshipSpec(spec, "material:binding:physics", False).targetPathList.explicitItems = physics_targets
        n_cut = int(cut_count[i])
        # a shard of one kind of face binds on the mesh; a mixed one binds the surface material on
        # the mesh and the interior one on a GeomSubset of its cut faces
        whole = "interior" if n_cut == f1 - f0 else "surface"
        RelationshipSpec(spec, "material:binding", False).targetPathList.explicitItems = targets[whole]
        if 0 < n_cut < f1 - f0:
            _author_interior_subset(spec, np.flatnonzero(data.is_cut[f0:f1]).astype(np.int32), targets["interior"])
        if progress is not None:
            progress(i + 1, n)


def _author_interior_subset(spec, faces: np.ndarray, targets) -> None:
    """The cut faces as GeomSubset "interior" of the materialBind family (non-overlapping: the other
    faces take the mesh's own binding)."""
    from pxr import Sdf, Vt

    T = Sdf.ValueTypeNames
    _attr(spec, "subsetFamily:materialBind:familyType", T.Token, "nonOverlapping", uniform=True)
    sub = Sdf.PrimSpec(spec, "interior", Sdf.SpecifierDef, "GeomSubset")
    _api_schemas(sub, ["MaterialBindingAPI"])
    _attr(sub, "familyName", T.Token, "materialBind", uniform=True)
    _attr(sub, "indices", T.IntArray, Vt.IntArray.FromNumpy(faces))
    Sdf.RelationshipSpec(sub, "material:binding", False).targetPathList.explicitItems = targets


def _author_bonds(holder, root, source: Source, n_shards: int, bonds, strength, variant: str | None):
    """A ``Bonds`` scope under ``holder``: the bond table (``UsdFractureBondsAPI``); returns its
    ``bondlayer.Joints`` (written to the joints' layer), at the shared face's centroid in both bodies'
    frames (the shards have no transform of their own, so both are the centroid). breakForce /
    breakTorque are ``Bonds.break_limits`` in stage units (F_stage = F_N / (kilogramsPerUnit *
    metersPerUnit))."""
    from pxr import Sdf, Vt

    from .bondlayer import Joints

    T = Sdf.ValueTypeNames
    force, torque = bonds.break_limits(strength.in_stage_units(source.meters_per_unit, source.kilograms_per_unit))
    check_float32("bond break forces", force, "--strength / --shear-strength")
    check_float32("bond break torques", torque, "--strength / --shear-strength")
    scope = Sdf.PrimSpec(holder, "Bonds", Sdf.SpecifierDef, "Scope")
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
    return Joints([str(p) for p in shard_paths], bonds.pairs, bonds.centroid, force, torque, variant=variant)
