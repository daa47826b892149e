"""The shard stage: one Mesh prim per shard with UsdPhysics rigid-body, collision and mass data.

The asset's layer is written through ``Sdf`` specs inside one ``Sdf.ChangeBlock`` (faster than
``UsdGeom`` calls) and saved atomically (``save``): crate (``.usdc``) unless the output asks for
text. Beside it: the bonds' joints in a crate layer of their own (``bondlayer``), and the shards in
crate layers of their own, ``SHARDS_PER_LAYER`` to a layer, written from arrays by ``shardcrate``
(several by worker processes): a planar shard one Mesh, a detailed one (``--noise``) an Xform body
holding its render Mesh and its planar cell as a guide collider Mesh.

Layout (``Name`` is the source prim's name, ``Parent`` its parent):

    over Parent (kind, variants = {fracture = "fractured"})   # one selection: intact or fractured
        variantSet "fracture": "fractured" deactivates the source, "intact" the fracture root
        def Xform "Name_fractured" (UsdFractureAPI)  # seed, count, method, source prim and volume
            def Scope "Looks" { Interior, Surface }  # only the ones the source does not give
            def Mesh "Shard_0000" (PhysicsRigidBodyAPI, PhysicsCollisionAPI,   # <out>.shards-0001.usdc
                                    PhysicsMeshCollisionAPI, PhysicsMassAPI, MaterialBindingAPI)
                GeomSubset "interior"                # the cut faces, bound to the interior material
            def Scope "Bonds" (UsdFractureBondsAPI)  # the bond table; the joints: <out>.bonds.usdc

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
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..geometry.mass import body_mass_properties
from ..geometry.shards import Fracture
from ..geometry.threads import cores
from ..options import DEFAULT_DENSITY_SI
from . import levelstage
from .bondlayer import Joints, write_joints_layer
from .facematerials import author_shard_materials, plan_shard_materials
from .meshdata import mesh_data
from .save import save_layer, staging
from .shardcrate import write_block_crate
from .shardspecs import SHARDS_PER_LAYER, ShardBlock, ShardParent, parent_spec_in
from .sidecars import bonds_layer_name, check_not_a_sidecar, remove_stale, shard_layer_name
from .source import Source

if TYPE_CHECKING:
    from ..mechanics.bonds import Bonds, Strength
    from ..mechanics.levels import Levels

OUTPUT_EXTENSIONS = (".usdc", ".usda", ".usd", ".usdz")
INTERIOR_COLOR = (0.55, 0.5, 0.45)
SURFACE_COLOR = (0.7, 0.7, 0.7)
PATTERN_SET = "pattern"  #: the root's variant set when a build writes several patterns


@dataclass(frozen=True)
class Pattern:
    """One fracture pattern to write: the fracture, its bonds (None: loose shards) and the glue's
    strengths; name: its variant's name when the stage holds several patterns; levels: its chunk tree
    (``mechanics.levels.Levels``, None: one level), with the level-1 chunks' ``chunk_bonds`` and
    level_strengths, the ``Strength`` of each level's bonds (level 1 first)."""

    fracture: Fracture
    bonds: Bonds | None = None
    strength: Strength | None = None
    name: str | None = None
    levels: Levels | None = None
    chunk_bonds: Bonds | None = None
    level_strengths: tuple | None = None


@dataclass(frozen=True)
class PatternPlan:
    """Where a pattern goes: the prim (or variant) that holds its shards and its ``ShardBlock``s
    (made as they are reached), one crate layer of their own each."""

    pattern: Pattern
    holder: ShardParent
    blocks: "ShardBlocks"


@dataclass(frozen=True)
class StagePlan:
    """Everything a written stage holds, decided before any layer is written (``plan_stage``).

    root: the fracture root's path; density: stage units (mass per cubed distance unit); materials:
    (interior, surface) paths the shards bind, given_materials: whether the source gives each
    (else the root's Looks carries it); self_contained: flattened (``--flatten``, ``.usdz``);
    bonds_layer, shard_layers: the names of the layers beside ``out`` (None, []: none)."""

    source: Source
    out: str
    root: str
    density: float
    materials: tuple
    given_materials: tuple
    self_contained: bool
    patterns: list
    record: dict | None
    bonds_layer: str | None
    shard_layers: list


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
    check_not_a_sidecar(out)
    return out


def default_output_path(source_path: str, ext: str = ".usdc") -> str:
    """``cube.usda`` -> ``cube.fractured.usdc`` next to the source (crate: text only when asked)."""
    stem = os.path.splitext(source_path)[0]
    return f"{stem}.fractured{ext}"


def plan_stage(source: Source, patterns: list, out: str, *, density_si: float | None = None, flatten: bool = False,
               interior_material: str | None = None, root_name: str | None = None,
               record: dict | None = None) -> StagePlan:
    """The ``StagePlan`` of writing ``patterns`` (``Pattern`` list: one, or several written as the
    variants of ``PATTERN_SET``) of ``source`` to ``out`` (.usdc/.usda/.usd/.usdz), every input
    checked. density_si: kg/m^3 (None: the source's); interior_material: a Material prim of the
    source for the cut faces; record: what the build records on the root (``usdfracture:options``,
    JSON: its options, the source's sha256, the shard and bond counts), or None."""
    from pxr import Sdf

    check_output_path(source.path, out)
    density = stage_density(source, density_si)
    if interior_material is not None:
        mat = source.stage.GetPrimAtPath(interior_material) if Sdf.Path.IsValidPathString(interior_material) else None
        if not mat or mat.GetTypeName() != "Material":
            raise InputError(f"--interior-material {interior_material}: no Material prim at that path in the source")
    root = Sdf.Path(source.parent_path).AppendChild(root_name or f"{Sdf.Path(source.prim_path).name}_fractured")
    if source.stage.GetPrimAtPath(root):
        raise InputError(f"{source.path}: {root} already exists; the source seems fractured already")
    materials = (interior_material or str(root.AppendPath("Looks/Interior")),
                 source.render_material or str(root.AppendPath("Looks/Surface")))
    plans = []
    for p in patterns:
        holder = ShardParent(str(root), PATTERN_SET, p.name) if len(patterns) > 1 else ShardParent(str(root))
        chunks = None if p.levels is None else levelstage.leaf_chunk_names(p.levels)
        plans.append(PatternPlan(p, holder, shard_blocks(p.fracture, source, density, materials, chunks)))
    count = sum(len(p.blocks) for p in plans)
    glued = any(p.bonds is not None and len(p.bonds) for p in patterns)
    return StagePlan(source, out, str(root), density, materials, (interior_material is not None,
                     source.render_material is not None), flatten or os.path.splitext(out)[1].lower() == ".usdz",
                     plans, record, bonds_layer_name(out) if glued else None,
                     [shard_layer_name(out, k) for k in range(1, count + 1)])


def write_plan(plan: StagePlan, *, workers: int | None = None, progress=None) -> dict:
    """Write the stage ``plan`` describes and return a summary dict: out, shards, volume, density,
    mass (stage units), root, and the layers beside it.

    workers: processes writing the shard layers when there are several (default: one per core).
    progress(done, total[, what]): shards written, then (0, 0, "saving") while the layers are saved."""
    from pxr import Sdf

    source, out = plan.source, plan.out
    several = len(plan.shard_layers) > 1
    with staging(out) as tmp, _StagedLayers(tmp, workers if several else 0, progress) as staged:
        # the shards go to crate layers of their own (several written by the workers while the
        # next block is computed)
        face_materials, volume, leaves = [], 0.0, []
        names = iter(plan.shard_layers)
        meta = _unit_metadata(source)
        for k, pattern in enumerate(plan.patterns):
            gathered = None
            if pattern.pattern.levels is not None:
                gathered = levelstage.LeafData.empty(planar=not pattern.pattern.fracture.detailed)
            leaves.append(gathered)
            for block in pattern.blocks:
                if gathered is not None:
                    gathered.add(block)
                if k == 0:
                    volume += float(block.data.volume.sum())
                face_materials.append((pattern.holder, plan_shard_materials(block, source.surface_materials,
                                                                            plan.materials[1])))
                staged.submit(next(names), len(block.names), write_block_crate, block, pattern.holder, meta)
        layer = _asset_layer(source, out, plan.self_contained, [plan.bonds_layer] * bool(plan.bonds_layer)
                             + plan.shard_layers)
        joints = _author_asset(layer, plan, leaves)
        with Sdf.ChangeBlock():
            for holder, shard_materials in face_materials:
                if shard_materials:
                    author_shard_materials(parent_spec_in(layer, holder), shard_materials)
        if plan.bonds_layer:
            staged.submit(plan.bonds_layer, 0, _write_joints, {"defaultPrim": layer.defaultPrim, **meta},
                          plan.root, joints, _joints_variant_set(plan))
        save_layer(layer, out, plan.self_contained, tuple(staged.names), tmp, ready=staged.wait)
    beside = [] if plan.self_contained else staged.names
    remove_stale(out, beside)
    return dict(out=out, shards=len(plan.patterns[0].pattern.fracture), volume=volume, density=plan.density,
                mass=volume * plan.density, root=plan.root,
                bonds_layer=None if plan.self_contained else plan.bonds_layer,
                shard_layers=[] if plan.self_contained else plan.shard_layers,
                source_layer=None if plan.self_contained or source.is_mesh_file else layer.subLayerPaths[-1])


def _asset_layer(source: Source, out: str, self_contained: bool, sidecars: list):
    """The asset's layer, empty but for its metadata and sublayers: the ``sidecars`` (names beside
    ``out``), then the source (relative path; absolute when it is flattened away on save; copied
    in for a mesh file, which has no layer to refer to)."""
    from pxr import Sdf

    layer = Sdf.Layer.CreateAnonymous(".usda")
    for name in sidecars:
        layer.subLayerPaths.append(name)
    if source.is_mesh_file:
        Sdf.CopySpec(source.stage.GetRootLayer(), "/World", layer, "/World")
    elif self_contained:
        layer.subLayerPaths.append(os.path.abspath(source.path))
    else:
        rel = os.path.relpath(os.path.abspath(source.path), os.path.dirname(os.path.abspath(out)))
        layer.subLayerPaths.append(rel.replace(os.sep, "/"))
    _author_metadata(layer, source)
    return layer


def _joints_variant_set(plan: StagePlan) -> str | None:
    """The variant set the joints go into: the patterns', or with levels the ``fractureLevel`` set
    (levels and several patterns are not made together, ``options.BuildOptions.check``)."""
    if len(plan.patterns) > 1:
        return PATTERN_SET
    return levelstage.LEVEL_SET if plan.patterns[0].pattern.levels is not None else None


def _author_asset(layer, plan: StagePlan, leaves: list) -> list:
    """Author everything but the shard and joints layers into ``layer``: variants, kind, the root,
    the materials the source does not give, each pattern's attributes and bond table (and with
    levels, ``leaves``' ``levelstage.LeafData``, the chunks and their variants). Returns the
    patterns' ``bondlayer.Joints``."""
    from pxr import Sdf

    source, root = plan.source, Sdf.Path(plan.root)
    interior_given, surface_given = plan.given_materials
    joints = []
    with Sdf.ChangeBlock():
        _author_variants(layer, source, Sdf.Path(source.parent_path), root)
        _author_kind(layer, source)
        root_spec = _author_root(layer, source, root, plan.density, plan.record)
        if not interior_given:
            _author_material(layer, root.AppendChild("Looks"), "Interior", INTERIOR_COLOR)
        if not surface_given:
            _author_material(layer, root.AppendChild("Looks"), "Surface", SURFACE_COLOR)
        several = len(plan.patterns) > 1
        if several:
            root_spec.variantSetNameList.prependedItems = [PATTERN_SET]
            root_spec.variantSelections[PATTERN_SET] = plan.patterns[0].pattern.name
        for planned, gathered in zip(plan.patterns, leaves):
            pattern = planned.pattern
            holder = parent_spec_in(layer, planned.holder)
            _author_pattern_attrs(holder, pattern.fracture)
            n = len(pattern.fracture)
            if pattern.levels is not None:
                joints += _author_levels(holder, root, source, plan, pattern, gathered)
            elif pattern.bonds is not None and len(pattern.bonds):
                joints.append(_author_bonds(holder, root, source, [shard_name(i, n) for i in range(n)],
                                            pattern.bonds, pattern.strength, pattern.name if several else None))
    return joints


def _author_levels(holder, root, source: Source, plan: StagePlan, pattern: Pattern, leaves) -> list:
    """A levels pattern: its chunks and their variants (``levelstage``), the leaf bond table with
    each bond's level (its joints in the ``shards`` variant) and the chunks' own table (in the
    ``chunks`` variant). Returns both ``bondlayer.Joints``."""
    from pxr import Sdf, Vt

    n = len(pattern.fracture)
    leaf_names = [shard_name(i, n) for i in range(n)]
    chunk_names = levelstage.author_levels(holder, pattern.levels, leaf_names, leaves, plan.density,
                                           plan.source.physics_material, pattern.fracture.detailed)
    chunk_of_leaf = pattern.levels.chunks
    leaf_paths = [f"{chunk_names[c]}/{name}" for c, name in zip(chunk_of_leaf.tolist(), leaf_names)]
    levels = pattern.levels.bond_level
    scale = np.array([s.tensile / pattern.strength.tensile for s in pattern.level_strengths])[levels - 1]
    leaf_joints = _author_bonds(holder, root, source, leaf_paths, pattern.bonds, pattern.strength,
                                levelstage.SHARDS, scale=scale)
    scope = holder.nameChildren["Bonds"]
    T = Sdf.ValueTypeNames
    _attr(scope, "usdfracture:bonds:level", T.IntArray, Vt.IntArray.FromNumpy(levels.astype(np.int32)))
    _attr(scope, "usdfracture:bonds:levelTensileStrength", T.DoubleArray,
          Vt.DoubleArray([float(s.tensile) for s in pattern.level_strengths]))
    chunks_variant = holder.variantSets[levelstage.LEVEL_SET].variants[levelstage.CHUNKS].primSpec
    chunk_joints = _author_bonds(chunks_variant, root, source, chunk_names, pattern.chunk_bonds,
                                 pattern.level_strengths[0], levelstage.CHUNKS, scope_name="ChunkBonds")
    return [leaf_joints, chunk_joints]


def shard_blocks(fr: Fracture, source: Source, density: float, materials: tuple,
                 chunks: list | None = None) -> ShardBlocks:
    """The fracture's shards as ``ShardBlock``s (``ShardBlocks``: one, or ``SHARDS_PER_LAYER`` at a
    time when there are more, the same count on every machine: the layers are part of the output).
    density: stage units; materials: (interior, surface) Material paths; chunks: (n,) the chunk
    Xform each shard goes under (None: none)."""
    n = len(fr)
    count = -(-n // SHARDS_PER_LAYER) if n > SHARDS_PER_LAYER else 1
    return ShardBlocks(fr, source, density, materials, tuple(k * n // count for k in range(count + 1)),
                       None if chunks is None else tuple(chunks))


@dataclass(frozen=True)
class ShardBlocks:
    """The ``ShardBlock``s of a fracture, each computed when it is reached (its ``len`` known
    first): shards ``bounds[j]`` .. ``bounds[j + 1] - 1`` in block j."""

    fracture: Fracture
    source: Source
    density: float
    materials: tuple
    bounds: tuple
    chunks: tuple | None = None

    def __len__(self) -> int:
        return len(self.bounds) - 1

    def __iter__(self):
        n = len(self.fracture)
        names = [shard_name(i, n) for i in range(n)]
        convex = np.asarray(self.fracture.collider.convex, bool)  # a detailed fracture collides as its planar cells
        for a, b in zip(self.bounds[:-1], self.bounds[1:]):
            block = _shard_block(self.fracture, self.source, self.density, self.materials, names, convex, a, b)
            yield block if self.chunks is None else replace(block, chunks=self.chunks[a:b])


def _shard_block(fr: Fracture, source: Source, density: float, materials, names, convex, a: int, b: int):
    """The ``ShardBlock`` of shards a .. b - 1, with mass properties in stage units checked to fit
    float32 (a detailed fracture: its detailed meshes render, its planar cells collide)."""
    data = mesh_data(fr, source, a, b)
    collider = mesh_data(fr.collider, source, a, b) if fr.detailed else None
    mass, moments, quats = body_mass_properties(data.volume, data.inertia_unit, density)
    check_float32("shard masses", mass, "--density (or the stage's metersPerUnit)")
    check_float32("shard inertia", moments, "--density (or the stage's metersPerUnit)", positive=False)
    hulls = {}
    for i in np.flatnonzero(~convex[a:b]).tolist():
        pieces = fr.collider.collision_hulls(a + i)
        hulls[i] = (np.vstack(pieces).astype(np.float32), np.array([len(h) for h in pieces], np.int32))
    interior, surface = materials
    return ShardBlock(first=a, names=names[a:b], data=data, mass=mass, com=data.com, moments=moments,
                      quats=quats, convex=convex[a:b], hulls=hulls, interior=interior, surface=surface,
                      physics=source.physics_material, collider=collider)


class _StagedLayers:
    """Layers written beside the asset's into the staging folder ``tmp``, by ``workers`` worker
    processes (None: one per core; 0: a thread of this process): ``submit`` a layer's writer,
    ``names`` of the layers in order, ``wait`` for all (telling ``progress`` the shards written, then
    that the layers are being saved); a context manager that stops the workers on leaving (at once
    on an error)."""

    def __init__(self, tmp: str, workers: int | None, progress=None):
        self._tmp, self._progress = tmp, progress
        self._workers = max(1, workers or cores()) if workers != 0 else 0
        self._pool = None
        self._pending = []
        self.names = []

    def __enter__(self) -> _StagedLayers:
        if self._workers:
            from .workers import WorkerPool

            self._pool = WorkerPool(self._workers)
        else:
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(1)
        return self

    def __exit__(self, kind, value, tb) -> None:
        if self._workers:
            self._pool.close(cancel=kind is not None)
        else:
            self._pool.shutdown(wait=True, cancel_futures=kind is not None)

    def submit(self, name: str, shards: int, write, *args) -> None:
        """Write layer ``name`` (of ``shards`` shards, for the progress) by ``write(*args, path)``, a
        module's top-level function."""
        self.names.append(name)
        self._pending.append((shards, self._pool.submit(write, *args, os.path.join(self._tmp, name))))

    def wait(self) -> None:
        """Wait for every layer, reporting shards written; a writer's error is raised here."""
        total = sum(k for k, _ in self._pending)
        done = 0
        for k, future in self._pending:
            future.result()
            done += k
            if self._progress is not None and k:
                self._progress(done, total)
        if self._progress is not None:
            self._progress(0, 0, "saving")


def _write_joints(metadata: dict, root: str, joints: list, variant_set: str | None, path: str) -> str:
    """``bondlayer.write_joints_layer`` with the path last, as ``_StagedLayers`` calls writers."""
    write_joints_layer(path, metadata, root, joints, variant_set)
    return path


def _unit_metadata(source: Source) -> dict:
    return {"metersPerUnit": source.meters_per_unit, "kilogramsPerUnit": source.kilograms_per_unit,
            "upAxis": source.up_axis}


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


def _author_bonds(holder, root, source: Source, bodies: list, bonds, strength, variant: str | None, *,
                  scale: np.ndarray | None = None, scope_name: str = "Bonds"):
    """A ``scope_name`` scope under ``holder``: the bond table (``UsdFractureBondsAPI``) of bonds
    between the ``bodies`` (paths relative to the fracture root ``root``); returns its
    ``bondlayer.Joints`` (written to the joints' layer), at the shared face's centroid in both bodies'
    frames (the bodies have no transform of their own, so both are the centroid). breakForce /
    breakTorque are ``Bonds.break_limits`` in stage units (F_stage = F_N / (kilogramsPerUnit *
    metersPerUnit)), times ``scale`` (b,) (a levels build: each bond's level strength over the table's)."""
    from pxr import Sdf, Vt

    T = Sdf.ValueTypeNames
    force, torque = bonds.break_limits(strength.in_stage_units(source.meters_per_unit, source.kilograms_per_unit))
    if scale is not None:
        force, torque = force * scale, torque * scale
    check_float32("bond break forces", force, "--strength / --shear-strength")
    check_float32("bond break torques", torque, "--strength / --shear-strength")
    scope = Sdf.PrimSpec(holder, scope_name, Sdf.SpecifierDef, "Scope")
    _api_schemas(scope, ["UsdFractureBondsAPI"])
    f32 = lambda a: np.ascontiguousarray(a, dtype=np.float32)  # noqa: E731
    shard_paths = [root.AppendPath(p) for p in bodies]
    _attr(scope, "usdfracture:bonds:shards", T.Int2Array, Vt.Vec2iArray.FromNumpy(bonds.pairs.astype(np.int32)))
    Sdf.RelationshipSpec(scope, "usdfracture:bonds:bodies", False).targetPathList.explicitItems = shard_paths
    _attr(scope, "usdfracture:bonds:area", T.FloatArray, Vt.FloatArray.FromNumpy(f32(bonds.area)))
    _attr(scope, "usdfracture:bonds:centroid", T.Point3fArray, Vt.Vec3fArray.FromNumpy(f32(bonds.centroid)))
    _attr(scope, "usdfracture:bonds:normal", T.Normal3fArray, Vt.Vec3fArray.FromNumpy(f32(bonds.normal)))
    _attr(scope, "usdfracture:bonds:axis", T.Vector3fArray, Vt.Vec3fArray.FromNumpy(f32(bonds.axis)))
    _attr(scope, "usdfracture:bonds:secondMoments", T.Float3Array, Vt.Vec3fArray.FromNumpy(f32(bonds.second_moments)))
    _attr(scope, "usdfracture:bonds:sectionModuli", T.Float3Array, Vt.Vec3fArray.FromNumpy(f32(bonds.section_moduli)))
    _attr(scope, "usdfracture:bonds:diagonalModuli", T.Float2Array, Vt.Vec2fArray.FromNumpy(f32(bonds.diagonal_moduli)))
    _attr(scope, "usdfracture:bonds:length", T.FloatArray, Vt.FloatArray.FromNumpy(f32(bonds.length)))
    _attr(scope, "usdfracture:bonds:tensileStrength", T.Double, float(strength.tensile))
    _attr(scope, "usdfracture:bonds:compressiveStrength", T.Double, float(strength.compressive))
    _attr(scope, "usdfracture:bonds:shearStrength", T.Double, float(strength.shear))
    return Joints([str(p) for p in shard_paths], bonds.pairs, bonds.centroid, force, torque, scope=(scope_name,),
                  variant=variant)
