"""Fracture levels on the stage: chunk ``Xform``s holding their leaf shards, and the ``fractureLevel``
variant set that chooses which of them are the rigid bodies.

Layout of a levels build (``Chunk_007`` a level-1 chunk; its leaves keep their global names):

    def Xform "Name_fractured" (variants = {fractureLevel = "chunks"})
        def Xform "Chunk_007" (UsdFractureChunkAPI)  # the shard layers put its leaves under it
            def Mesh "Shard_0042" (PhysicsCollisionAPI, PhysicsMeshCollisionAPI, ...)  # no body here
        def Scope "Bonds" (UsdFractureBondsAPI)   # the leaf bond table, with each bond's level
        variantSet "fractureLevel":
            "chunks": over Chunk_007 (PhysicsRigidBodyAPI, PhysicsMassAPI)   # the union's exact mass
                          def Scope "Colliders" { def Mesh "Shard_0042" (guide, the leaf's collider) }
                          over Shard_0042 { physics:collisionEnabled = false }  # renders only
                      def Scope "ChunkBonds" (UsdFractureBondsAPI)  # joints between chunks
            "shards": over Chunk_007 { over Shard_0042 (PhysicsRigidBodyAPI, PhysicsMassAPI) }
                      and the leaf joints under Bonds

No rigid body is nested in another in either variant. A chunk's colliders are its leaves' own
(convex hulls, or the stored decomposition of a non-convex leaf), as guide Meshes: its render
Meshes are the leaves, so every reader sees each piece and the body's mass data is the union's. A
detailed leaf (rough faces) already has a guide collider of its own, which collides for its chunk.
Variant opinions are weaker than the shard layers' own, so what differs between the variants is
only what the shard layers leave unauthored: the body APIs, the mass and ``collisionEnabled``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .info import CHUNK_API
from .shardtable import BODY_APIS

LEVEL_SET = "fractureLevel"  #: the variant set choosing what a plain engine simulates
CHUNKS, SHARDS = "chunks", "shards"  #: its variants: level-1 chunk bodies, or the leaves


def chunk_name(i: int, count: int) -> str:
    """``Chunk_007``: zero-padded to at least 3 digits, to the width of the largest index."""
    return f"Chunk_{i:0{max(3, len(str(count - 1)))}d}"


@dataclass
class LeafData:
    """What the variants need of the n leaves, gathered from the shard blocks as they are made
    (stage units): mass (n,), com (n, 3), moments (n, 3), quats (n, 4) (w, x, y, z) of each leaf as
    a body; volume (n,), centre (n, 3), inertia_unit (n, 3, 3) of its stored points at unit density;
    colliders: for planar leaves, [(points (p, 3) float32, counts (f,), indices (m,), extent (2, 3),
    hulls None or (points, counts))] per leaf; None for detailed leaves (their guide collider serves)."""

    mass: list
    com: list
    moments: list
    quats: list
    volume: list
    centre: list
    inertia_unit: list
    colliders: list | None

    @classmethod
    def empty(cls, planar: bool) -> "LeafData":
        return cls([], [], [], [], [], [], [], [] if planar else None)

    def add(self, block) -> None:
        """Gather one ``shardspecs.ShardBlock``'s leaves."""
        self.mass.append(block.mass)
        self.com.append(block.com)
        self.moments.append(block.moments)
        self.quats.append(block.quats)
        self.volume.append(block.data.volume)
        self.centre.append(block.data.com)
        self.inertia_unit.append(block.data.inertia_unit)
        if self.colliders is not None:
            d = block.data
            for i in range(len(block.names)):
                f0, f1 = d.face_start[i], d.face_start[i + 1]
                self.colliders.append((d.points[d.point_start[i]:d.point_start[i + 1]], d.counts[f0:f1],
                                       d.indices[d.slot_start[f0]:d.slot_start[f1]], d.extents[i],
                                       block.hulls.get(i)))

    def arrays(self) -> dict:
        return {name: np.concatenate(getattr(self, name)) for name in
                ("mass", "com", "moments", "quats", "volume", "centre", "inertia_unit")}


def chunk_mass(leaves: dict, chunk_of_leaf: np.ndarray, density: float) -> tuple:
    """(mass (c,), com (c, 3), moments (c, 3), quats (c, 4)) of the level-1 chunks in stage units:
    the parallel-axis sum of their leaves' stored mass properties (``LeafData.arrays``)."""
    from ..geometry.mass import body_mass_properties, union_mass_properties

    count = int(chunk_of_leaf.max()) + 1
    volume, com, inertia = union_mass_properties(leaves["volume"], leaves["centre"], leaves["inertia_unit"],
                                                 chunk_of_leaf, count)
    mass, moments, quats = body_mass_properties(volume, inertia, density)
    return mass, com, moments, quats


def author_levels(holder, levels, leaf_names: list, leaves: LeafData, density: float, physics: str | None,
                  detailed: bool) -> list:
    """Author the chunk Xforms under ``holder`` (the pattern's ``Sdf.PrimSpec``) and the
    ``fractureLevel`` variant set (see the module notes); returns the chunk names. levels: the
    pattern's ``mechanics.levels.Levels``; leaf_names: (n,) shard names; physics: the physics
    material every collider binds (None: none); detailed: leaves are Xform bodies of rough meshes."""
    from pxr import Sdf

    chunk = levels.chunks
    count = int(chunk.max()) + 1
    names = [chunk_name(i, count) for i in range(count)]
    for name in names:
        spec = Sdf.PrimSpec(holder, name, Sdf.SpecifierDef, "Xform")
        spec.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=[CHUNK_API]))
    holder.variantSetNameList.prependedItems = [LEVEL_SET]
    holder.variantSelections[LEVEL_SET] = CHUNKS
    vset = Sdf.VariantSetSpec(holder, LEVEL_SET)
    data = leaves.arrays()
    _author_chunk_bodies(Sdf.VariantSpec(vset, CHUNKS).primSpec, names, chunk, leaf_names, data, leaves.colliders,
                         density, physics, detailed)
    shards = Sdf.VariantSpec(vset, SHARDS).primSpec
    chunk_specs = [Sdf.PrimSpec(shards, name, Sdf.SpecifierOver) for name in names]
    for i, name in enumerate(leaf_names):
        spec = Sdf.PrimSpec(chunk_specs[chunk[i]], name, Sdf.SpecifierOver)
        _body(spec, data["mass"][i], data["com"][i], data["moments"][i], data["quats"][i])
    return names


def _author_chunk_bodies(variant, names: list, chunk: np.ndarray, leaf_names: list, data: dict, colliders,
                         density: float, physics: str | None, detailed: bool) -> None:
    """The ``chunks`` variant: each chunk a body with the union's mass; planar leaves render only,
    their colliders copied as guide Meshes under the chunk's ``Colliders`` scope."""
    from pxr import Sdf

    mass, com, moments, quats = chunk_mass(data, chunk, density)
    T = Sdf.ValueTypeNames
    for c, name in enumerate(names):
        spec = Sdf.PrimSpec(variant, name, Sdf.SpecifierOver)
        _body(spec, mass[c], com[c], moments[c], quats[c])
        if detailed:
            continue
        scope = Sdf.PrimSpec(spec, "Colliders", Sdf.SpecifierDef, "Scope")
        for i in np.flatnonzero(chunk == c).tolist():
            leaf = Sdf.PrimSpec(spec, leaf_names[i], Sdf.SpecifierOver)
            _attr(leaf, "physics:collisionEnabled", T.Bool, False)
            _collider(scope, leaf_names[i], colliders[i], physics)


def _body(spec, mass, com, moments, quat) -> None:
    """Body APIs and mass attributes (stage units) on ``spec``."""
    from pxr import Gf, Sdf

    T = Sdf.ValueTypeNames
    spec.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=list(BODY_APIS)))
    _attr(spec, "physics:mass", T.Float, float(mass))
    _attr(spec, "physics:centerOfMass", T.Point3f, Gf.Vec3f(*map(float, com)))
    _attr(spec, "physics:diagonalInertia", T.Float3, Gf.Vec3f(*map(float, moments)))
    _attr(spec, "physics:principalAxes", T.Quatf, Gf.Quatf(*map(float, quat)))


def _collider(scope, name: str, collider: tuple, physics: str | None) -> None:
    """A guide collider Mesh ``name`` under ``scope``: a leaf's points and faces, collided as its
    hull (or its stored decomposition ``hulls`` when the leaf is not convex)."""
    from pxr import Sdf, Vt

    points, counts, indices, extent, hulls = collider
    T = Sdf.ValueTypeNames
    spec = Sdf.PrimSpec(scope, name, Sdf.SpecifierDef, "Mesh")
    apis = ["PhysicsCollisionAPI", "PhysicsMeshCollisionAPI"]
    if hulls is not None:
        apis.append("UsdFractureHullsAPI")
    spec.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=apis))
    _attr(spec, "points", T.Point3fArray, Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(points, np.float32)))
    _attr(spec, "faceVertexCounts", T.IntArray, Vt.IntArray.FromNumpy(np.ascontiguousarray(counts, np.int32)))
    _attr(spec, "faceVertexIndices", T.IntArray, Vt.IntArray.FromNumpy(np.ascontiguousarray(indices, np.int32)))
    _attr(spec, "extent", T.Float3Array, Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(extent, np.float32)))
    _attr(spec, "subdivisionScheme", T.Token, "none", uniform=True)  # a polygonal mesh, as the shards say
    normals = _attr(spec, "primvars:normals", T.Normal3fArray, Vt.Vec3fArray.FromNumpy(_face_normals(points, counts,
                                                                                                    indices)))
    normals.SetInfo("interpolation", "uniform")
    _attr(spec, "purpose", T.Token, "guide", uniform=True)
    _attr(spec, "physics:approximation", T.Token, "convexHull" if hulls is None else "convexDecomposition",
          uniform=True)
    if hulls is not None:
        _attr(spec, "usdfracture:hulls:points", T.Point3fArray, Vt.Vec3fArray.FromNumpy(hulls[0]))
        _attr(spec, "usdfracture:hulls:counts", T.IntArray, Vt.IntArray.FromNumpy(hulls[1]))
    if physics is not None:
        r = Sdf.RelationshipSpec(spec, "material:binding:physics", False)
        r.targetPathList.explicitItems = [Sdf.Path(physics)]
        spec.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=[*apis, "MaterialBindingAPI"]))


def _face_normals(points: np.ndarray, counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """(f, 3) float32 unit normals of a collider's faces (Newell's method)."""
    from ..geometry.polygons import unit_normals

    offsets = np.r_[0, np.cumsum(counts)].astype(np.int64)
    return np.ascontiguousarray(unit_normals(np.asarray(points, np.float64), offsets, np.asarray(indices, np.int64)),
                                dtype=np.float32)


def _attr(spec, name, type_name, value, *, uniform=False):
    from pxr import Sdf

    a = Sdf.AttributeSpec(spec, name, type_name, Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying)
    a.default = value
    return a


def leaf_chunk_names(levels) -> list:
    """(n,) the name of the level-1 chunk each leaf of ``levels`` goes under."""
    count = int(levels.chunks.max()) + 1
    names = [chunk_name(i, count) for i in range(count)]
    return [names[c] for c in levels.chunks.tolist()]


def _level_set(stage):
    """The ``fractureLevel`` variant set of the stage's first fracture root with levels, or None."""
    from .info import fracture_roots

    for root in fracture_roots(stage):
        vset = root.GetVariantSets().GetVariantSet(LEVEL_SET)
        if vset and vset.GetVariantNames():
            return vset
    return None


def level_variants(stage) -> list:
    """The ``fractureLevel`` variants of a stage's fracture roots (``[CHUNKS, SHARDS]``), or [] when
    none has levels."""
    vset = _level_set(stage)
    return [] if vset is None else [name for name in (CHUNKS, SHARDS) if name in vset.GetVariantNames()]


def selected_variant(stage) -> str | None:
    """The ``fractureLevel`` variant the stage selects (None: no levels)."""
    vset = _level_set(stage)
    return None if vset is None else vset.GetVariantSelection()


def checked_level(stage, level: str | None) -> list:
    """``level_variants(stage)``, refusing a ``level`` (``--level``) the stage does not have."""
    from ..errors import InputError

    variants = level_variants(stage)
    if level is not None and level not in variants:
        have = "the levels " + ", ".join(variants) if variants else "no fracture levels"
        raise InputError(f"--level {level}: the stage has {have}")
    return variants


class selected_level:
    """A context manager: every fracture root of ``stage`` with levels shows variant ``name`` of
    ``fractureLevel``, chosen in the stage's session layer; what that layer said before is put back
    on leaving."""

    def __init__(self, stage, name: str):
        self.stage, self.name, self._before = stage, name, []

    def __enter__(self):
        from pxr import Sdf

        from .info import fracture_roots

        session = self.stage.GetSessionLayer()
        for root in fracture_roots(self.stage):
            vset = root.GetVariantSets().GetVariantSet(LEVEL_SET)
            if vset and self.name in vset.GetVariantNames():
                spec = Sdf.CreatePrimInLayer(session, root.GetPath())
                self._before.append((spec, spec.variantSelections.get(LEVEL_SET)))
                spec.variantSelections[LEVEL_SET] = self.name
        return self.stage

    def __exit__(self, *exc):
        for spec, before in self._before:
            if before is None:
                del spec.variantSelections[LEVEL_SET]
            else:
                spec.variantSelections[LEVEL_SET] = before
