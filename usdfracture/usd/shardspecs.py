"""The specs of the shard prims, from plain arrays, through ``Sdf``: a detailed fracture's Xform
bodies (render Mesh and planar collider) into the asset's own layer, or, past ``SHARDS_PER_LAYER``,
into layers of that many shards each, by worker processes. Planar shards go straight to crate
(``shardcrate``, the same specs); ``tests/test_crate.py`` holds the two to each other.

OpenUSD's crate writer gets slower per spec as a layer grows and writes one layer on one core, so
layers of ``SHARDS_PER_LAYER`` shards save faster than one large layer and are written side by side
on every core (figures: docs/benchmarks.md). A ``ShardBlock`` holds what
the specs of a run of shards need and pickles small, so a worker needs nothing else.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .meshdata import MeshData

SHARDS_PER_LAYER = 10_000  #: a fracture with more shards writes them in layers of this many
APIS = ("PhysicsRigidBodyAPI", "PhysicsCollisionAPI", "PhysicsMeshCollisionAPI", "PhysicsMassAPI",
        "MaterialBindingAPI")
COLLIDER_APIS = ("PhysicsCollisionAPI", "PhysicsMeshCollisionAPI", "MaterialBindingAPI")  #: a detailed shard's collider


@dataclass(frozen=True)
class ShardBlock:
    """Shards ``first`` .. ``first + len(names) - 1`` of a pattern. k shards.

    data: their ``MeshData`` (``MeshData.block``); mass (k,), com (k, 3), moments (k, 3), quats (k, 4)
    (w, x, y, z): mass properties in stage units; convex (k,) bool; hulls: {shard in block: (points
    (h, 3) float32, counts (c,) int32)} of the shards that are not convex; interior, surface,
    physics: material paths (physics None: no physics material); collider: the ``MeshData`` of
    the planar cells of a detailed fracture (None: each shard's Mesh is its own collider)."""

    first: int
    names: list
    data: MeshData
    mass: np.ndarray
    com: np.ndarray
    moments: np.ndarray
    quats: np.ndarray
    convex: np.ndarray
    hulls: dict
    interior: str
    surface: str
    physics: str | None
    collider: MeshData | None = None


@dataclass(frozen=True)
class Holder:
    """Where shards go: under prim ``path``, or into variant ``variant`` of its ``variant_set``."""

    path: str
    variant_set: str | None = None
    variant: str | None = None


def author_block(holder_spec, block: ShardBlock, progress=None, total: int | None = None) -> None:
    """One Mesh spec per shard of ``block`` under ``holder_spec`` (an ``Sdf.PrimSpec``; a detailed
    shard: an Xform body with a render Mesh and a guide collider Mesh). The hot loop: every
    per-shard array is cut from the block's flat arrays, and each attribute is one
    ``Sdf.AttributeSpec`` with its default. progress(done, total) after each shard."""
    from pxr import Gf, Sdf, Vt

    T = Sdf.ValueTypeNames
    data = block.data
    fs, ss = data.face_start, data.slot_start
    sv = data.st
    cut_count = np.add.reduceat(data.is_cut.astype(np.int64), fs[:-1]) if len(block.names) else []
    api_list = Sdf.TokenListOp.Create(prependedItems=list(APIS))
    hull_api_list = Sdf.TokenListOp.Create(prependedItems=[*APIS, "UsdFractureHullsAPI"])
    targets = {"interior": [Sdf.Path(block.interior)], "surface": [Sdf.Path(block.surface)]}
    physics_targets = [Sdf.Path(block.physics)] if block.physics else None
    AttributeSpec, RelationshipSpec, PrimSpec = Sdf.AttributeSpec, Sdf.RelationshipSpec, Sdf.PrimSpec
    uniform = Sdf.VariabilityUniform
    vec3, vec2, ints = Vt.Vec3fArray.FromNumpy, Vt.Vec2fArray.FromNumpy, Vt.IntArray.FromNumpy
    mass, com, moments, quats = (a.tolist() for a in (block.mass, block.com, block.moments, block.quats))
    total = total or len(block.names)

    def attr(spec, name, type_name, value, variability=Sdf.VariabilityVarying):
        AttributeSpec(spec, name, type_name, variability).default = value

    def primvar(spec, name, type_name, values, interpolation, indices=None):
        a = AttributeSpec(spec, name, type_name)
        a.default = values
        a.SetInfo("interpolation", interpolation)
        if indices is not None:
            AttributeSpec(spec, name + ":indices", T.IntArray).default = ints(indices)

    collider = block.collider
    body_apis = Sdf.TokenListOp.Create(prependedItems=["PhysicsRigidBodyAPI", "PhysicsMassAPI"])
    collider_apis = Sdf.TokenListOp.Create(prependedItems=list(COLLIDER_APIS))
    collider_hull_apis = Sdf.TokenListOp.Create(prependedItems=[*COLLIDER_APIS, "UsdFractureHullsAPI"])
    render_apis = Sdf.TokenListOp.Create(prependedItems=["MaterialBindingAPI"])

    def mesh(spec, d, i):  # points, faces and extent of shard i of MeshData d
        f0, f1 = d.face_start[i], d.face_start[i + 1]
        attr(spec, "points", T.Point3fArray, vec3(d.points[d.point_start[i] : d.point_start[i + 1]]))
        attr(spec, "faceVertexCounts", T.IntArray, ints(d.counts[f0:f1]))
        attr(spec, "faceVertexIndices", T.IntArray, ints(d.indices[d.slot_start[f0] : d.slot_start[f1]]))
        attr(spec, "extent", T.Float3Array, vec3(d.extents[i]))
        attr(spec, "subdivisionScheme", T.Token, "none", uniform)

    def normals(spec, d, i):  # shard i's normals of MeshData d
        f0, f1 = d.face_start[i], d.face_start[i + 1]
        n = d.normals
        values = vec3(n.values[n.value_start[i] : n.value_start[i + 1]])
        if d.uniform_normals[i]:  # indices only where faces share a normal (coplanar source triangles)
            repeats = len(values) < f1 - f0
            primvar(spec, "primvars:normals", T.Normal3fArray, values, "uniform", n.face_indices[f0:f1] if repeats else None)
        else:
            primvar(spec, "primvars:normals", T.Normal3fArray, values, "faceVarying",
                    n.indices[d.slot_start[f0] : d.slot_start[f1]])

    def looks(spec, i):  # normals, texture coordinates and render materials of shard i
        f0, f1 = fs[i], fs[i + 1]
        s0, s1 = ss[f0], ss[f1]
        normals(spec, data, i)
        primvar(spec, "primvars:st", T.TexCoord2fArray, vec2(sv.values[sv.value_start[i] : sv.value_start[i + 1]]),
                "faceVarying", sv.indices[s0:s1])
        n_cut = int(cut_count[i])
        # a shard of one kind of face binds on the mesh; a mixed one binds the surface material on
        # the mesh and each material on a GeomSubset of its faces
        whole = "interior" if n_cut == f1 - f0 else "surface"
        RelationshipSpec(spec, "material:binding", False).targetPathList.explicitItems = targets[whole]
        if 0 < n_cut < f1 - f0:
            _author_subsets(spec, data.is_cut[f0:f1], targets)

    def collision(spec, i):  # the collider of shard i: its approximation, hulls and physics material
        if block.convex[i]:
            attr(spec, "physics:approximation", T.Token, "convexHull", uniform)
        else:
            attr(spec, "physics:approximation", T.Token, "convexDecomposition", uniform)
            points, counts = block.hulls[i]
            attr(spec, "usdfracture:hulls:points", T.Point3fArray, vec3(points))
            attr(spec, "usdfracture:hulls:counts", T.IntArray, ints(counts))
        if physics_targets:
            RelationshipSpec(spec, "material:binding:physics", False).targetPathList.explicitItems = physics_targets

    def mass_properties(spec, i):
        attr(spec, "physics:mass", T.Float, mass[i])
        attr(spec, "physics:centerOfMass", T.Point3f, Gf.Vec3f(*com[i]))
        attr(spec, "physics:diagonalInertia", T.Float3, Gf.Vec3f(*moments[i]))
        attr(spec, "physics:principalAxes", T.Quatf, Gf.Quatf(*quats[i]))

    for i, name in enumerate(block.names):
        if collider is None:  # the shard's Mesh is its body, its render geometry and its collider
            spec = PrimSpec(holder_spec, name, Sdf.SpecifierDef, "Mesh")
            spec.SetInfo("apiSchemas", api_list if block.convex[i] else hull_api_list)
            mesh(spec, data, i)
            looks(spec, i)
            collision(spec, i)
            mass_properties(spec, i)
        else:  # a detailed shard: an Xform body holding its render Mesh and its planar collider (a guide)
            spec = PrimSpec(holder_spec, name, Sdf.SpecifierDef, "Xform")
            spec.SetInfo("apiSchemas", body_apis)
            mass_properties(spec, i)
            render = PrimSpec(spec, "render", Sdf.SpecifierDef, "Mesh")
            render.SetInfo("apiSchemas", render_apis)
            mesh(render, data, i)
            looks(render, i)
            cell = PrimSpec(spec, "collider", Sdf.SpecifierDef, "Mesh")
            cell.SetInfo("apiSchemas", collider_apis if block.convex[i] else collider_hull_apis)
            mesh(cell, collider, i)
            normals(cell, collider, i)  # asset rules want normals on every Mesh, guides too
            attr(cell, "purpose", T.Token, "guide", uniform)
            collision(cell, i)
        if progress is not None:
            progress(block.first + i + 1, total)


def _author_subsets(spec, is_cut: np.ndarray, targets) -> None:
    """GeomSubsets "surface" and "interior" of a shard with both kinds of face: a partition of the
    materialBind family, each bound to its material. The mesh's own binding (the surface) is the
    fallback; Blender reads only the subsets' bindings and would put unlisted faces on the first."""
    from pxr import Sdf, Vt

    T = Sdf.ValueTypeNames
    a = Sdf.AttributeSpec(spec, "subsetFamily:materialBind:familyType", T.Token, Sdf.VariabilityUniform)
    a.default = "partition"
    for name, faces in (("surface", np.flatnonzero(~is_cut)), ("interior", np.flatnonzero(is_cut))):
        sub = Sdf.PrimSpec(spec, name, Sdf.SpecifierDef, "GeomSubset")
        sub.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=["MaterialBindingAPI"]))
        Sdf.AttributeSpec(sub, "elementType", T.Token, Sdf.VariabilityUniform).default = "face"
        Sdf.AttributeSpec(sub, "familyName", T.Token, Sdf.VariabilityUniform).default = "materialBind"
        Sdf.AttributeSpec(sub, "indices", T.IntArray).default = Vt.IntArray.FromNumpy(faces.astype(np.int32))
        Sdf.RelationshipSpec(sub, "material:binding", False).targetPathList.explicitItems = targets[name]


def holder_spec_in(layer, holder: Holder):
    """The prim spec shards go under in ``layer``: ``over`` prims down to the holder (and its variant)."""
    from pxr import Sdf

    spec = Sdf.CreatePrimInLayer(layer, Sdf.Path(holder.path))
    if holder.variant_set is None:
        return spec
    vset = spec.variantSets.get(holder.variant_set) or Sdf.VariantSetSpec(spec, holder.variant_set)
    variant = vset.variants.get(holder.variant) or Sdf.VariantSpec(vset, holder.variant)
    return variant.primSpec


def write_block_layer(block: ShardBlock, holder: Holder, metadata: dict, path: str) -> str:
    """Write ``block``'s shards into a crate layer of their own at ``path`` (run in a worker process);
    returns the path. metadata: the asset layer's (upAxis, metersPerUnit, kilogramsPerUnit)."""
    from pxr import Sdf

    layer = Sdf.Layer.CreateAnonymous(".usdc")
    for key, value in metadata.items():
        layer.pseudoRoot.SetInfo(key, value)
    with Sdf.ChangeBlock():
        author_block(holder_spec_in(layer, holder), block)
    if not layer.Export(path):
        raise OSError(f"could not write {path}")
    return path
