"""The layer of a ``ShardBlock`` of planar shards written straight to crate (``crate.CrateWriter``):
the same specs ``shardspecs.author_block`` authors through Sdf, without a Python call per spec.

Each property of the block's shards is one column: its values are written for every shard at
once, and the shards are grouped by the properties they have (normals indexed or not, both
materials or one, convex or hull-decomposed), each group's specs and paths made as arrays.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import crate
from .crate import (
    ATTRIBUTE,
    DEF,
    INT,
    PRIM,
    QUATF,
    RELATIONSHIP,
    UNIFORM,
    VEC2F,
    VEC3F,
    rep,
)
from .shardspecs import APIS, Holder, ShardBlock

_UNIFORM = ("variability", rep(crate.VARIABILITY, UNIFORM, inlined=True))


def write_block_crate(block: ShardBlock, holder: Holder, metadata: dict, path: str) -> str:
    """Write ``block``'s shards (planar: ``block.collider`` is None) into a crate layer of their own
    at ``path``; returns the path. metadata: the asset layer's (upAxis, metersPerUnit,
    kilogramsPerUnit). The layer holds what ``shardspecs.write_block_layer`` writes."""
    if block.collider is not None:
        raise ValueError("write_block_crate writes planar shards; a detailed block goes through Sdf")
    from pxr import Sdf

    w = crate.CrateWriter()
    inner = Sdf.Path(holder.path)
    if holder.variant_set:
        inner = inner.AppendVariantSelection(holder.variant_set, holder.variant)
    parent = w.overs({str(inner): block.names}, metadata)[str(inner)]
    targets = {name: w.path(target) for name, target in (
        ("interior", block.interior), ("surface", block.surface), ("physics", block.physics)) if target}
    faces = _Faces.of(block)
    columns = _columns(w, block, faces)
    kinds = faces.kinds(block.convex)
    names = w.tokens(block.names)
    for key in sorted(set(kinds.tolist())):
        members = np.flatnonzero(kinds == key)
        template = _template(w, key, columns, faces.all_cut, targets, block.physics is not None)
        _write_group(w, parent, names[members], template, members)
    w.save(path)
    return path


@dataclass(frozen=True)
class _Faces:
    """What sets each of k shards' properties apart: all_cut (k,) (only interior faces), mixed
    (k,) (surface and interior faces: subsets), repeats (k,) (one normal per face, some shared:
    indexed), face_varying (k,) (smooth normals)."""

    all_cut: np.ndarray
    mixed: np.ndarray
    repeats: np.ndarray
    face_varying: np.ndarray

    @staticmethod
    def of(block: ShardBlock) -> _Faces:
        d = block.data
        fs = d.face_start
        faces_per_shard = np.diff(fs)
        cut_count = np.add.reduceat(d.is_cut.astype(np.int64), fs[:-1]) if len(block.names) else np.zeros(0, np.int64)
        return _Faces(all_cut=cut_count == faces_per_shard, mixed=(cut_count > 0) & (cut_count < faces_per_shard),
                      repeats=d.uniform_normals & (np.diff(d.normals.value_start) < faces_per_shard),
                      face_varying=~d.uniform_normals)

    def kinds(self, convex: np.ndarray) -> np.ndarray:
        """(k,) int: which properties each shard has (bit 0: indexed uniform normals, bit 1:
        face-varying normals, bit 2: both materials (subsets), bit 3: hull-decomposed)."""
        return (self.repeats.astype(np.int64) | self.face_varying.astype(np.int64) << 1
                | self.mixed.astype(np.int64) << 2 | (~np.asarray(convex, bool)).astype(np.int64) << 3)


def _arrays_of(w, value_type, flat, rows, run, members, k) -> np.ndarray:
    """(k,) reps: ``members``' arrays ``flat[rows]`` cut by ``run``; 0 for the other shards."""
    out = np.zeros(k, np.uint64)
    if len(members):
        out[members] = w.arrays(value_type, flat[rows], run)
    return out


def _columns(w, block: ShardBlock, faces: _Faces) -> dict:
    """Every value of the block's shards, written: {property: (k,) uint64 reps}."""
    d, k = block.data, len(block.names)
    fs, ss = d.face_start, d.slot_start
    slot_of_shard = ss[fs]
    n, st = d.normals, d.st
    cols = {
        "points": w.arrays(VEC3F, d.points, d.point_start),
        "faceVertexCounts": w.arrays(INT, d.counts, fs),
        "faceVertexIndices": w.arrays(INT, d.indices, slot_of_shard),
        "extent": w.arrays(VEC3F, d.extents.reshape(-1, 3), 2 * np.arange(k + 1)),
        "primvars:normals": w.arrays(VEC3F, n.values, n.value_start),
        "primvars:st": w.arrays(VEC2F, st.values, st.value_start),
        "primvars:st:indices": w.arrays(INT, st.indices, slot_of_shard),
        "physics:mass": crate.inline_floats(block.mass),
        "physics:centerOfMass": w.scalars(VEC3F, block.com),
        "physics:diagonalInertia": w.scalars(VEC3F, block.moments),
        "physics:principalAxes": w.scalars(QUATF, np.asarray(block.quats)[:, [1, 2, 3, 0]]),
    }
    normal_indices = np.zeros(k, np.uint64)
    members = np.flatnonzero(faces.repeats)
    normal_indices += _arrays_of(w, INT, n.face_indices, *crate.segments(fs, members), members, k)
    members = np.flatnonzero(faces.face_varying)
    normal_indices += _arrays_of(w, INT, n.indices, *crate.segments(slot_of_shard, members), members, k)
    cols["primvars:normals:indices"] = normal_indices
    members = np.flatnonzero(faces.mixed)
    rows, run = crate.segments(fs, members)
    local = (rows - np.repeat(fs[members], np.diff(run))).astype(np.int32)
    cut = d.is_cut[rows]
    for name, keep in (("surface", ~cut), ("interior", cut)):
        kept_run = np.zeros(len(members) + 1, np.int64)
        np.cumsum(np.add.reduceat(keep.astype(np.int64), run[:-1]) if len(members) else [], out=kept_run[1:])
        cols[f"{name}.indices"] = _arrays_of(w, INT, local[keep], np.arange(int(kept_run[-1])), kept_run, members, k)
    hull_members = np.flatnonzero(~np.asarray(block.convex, bool))
    points = [block.hulls[int(i)][0] for i in hull_members]
    counts = [block.hulls[int(i)][1] for i in hull_members]
    for name, parts, value_type in (("usdfracture:hulls:points", points, VEC3F),
                                    ("usdfracture:hulls:counts", counts, INT)):
        out = np.zeros(k, np.uint64)
        if len(hull_members):
            starts = np.zeros(len(parts) + 1, np.int64)
            np.cumsum([len(p) for p in parts], out=starts[1:])
            out[hull_members] = w.arrays(value_type, np.concatenate(parts), starts)
        cols[name] = out
    return cols


def _template(w, key: int, cols: dict, all_cut: np.ndarray, targets: dict, has_physics: bool) -> list:
    """The nodes of one kind of shard, depth first: [(local parent (-1: the holder), name,
    is property, spec type, fields [(field, scalar rep or (k,) reps)])]; the first is the shard."""
    indexed, face_varying, mixed, hulls = bool(key & 1), bool(key & 2), bool(key & 4), bool(key & 8)
    token = w.token_rep
    binding = {name: w.path_list_op([node]) for name, node in targets.items()}
    # a shard of one kind of face binds its material on the mesh; a mixed one the surface material
    whole = np.where(all_cut, np.uint64(binding["interior"]), np.uint64(binding["surface"]))

    def attr(name, type_name, value, *extra):
        fields = [("typeName", token(type_name))]
        if type_name == "token":
            fields.append(_UNIFORM)
        fields.append(("default", value))
        fields.extend(extra)
        return (0, name, True, ATTRIBUTE, fields)

    def rel(name, value):
        return (0, name, True, RELATIONSHIP, [_UNIFORM, ("targetPaths", value)])

    props = [
        attr("points", "point3f[]", cols["points"]),
        attr("faceVertexCounts", "int[]", cols["faceVertexCounts"]),
        attr("faceVertexIndices", "int[]", cols["faceVertexIndices"]),
        attr("extent", "float3[]", cols["extent"]),
        attr("subdivisionScheme", "token", token("none")),
        attr("primvars:normals", "normal3f[]", cols["primvars:normals"],
             ("interpolation", token("faceVarying" if face_varying else "uniform"))),
    ]
    if indexed or face_varying:
        props.append(attr("primvars:normals:indices", "int[]", cols["primvars:normals:indices"]))
    props += [
        attr("primvars:st", "texCoord2f[]", cols["primvars:st"], ("interpolation", token("faceVarying"))),
        attr("primvars:st:indices", "int[]", cols["primvars:st:indices"]),
        rel("material:binding", whole),
    ]
    if mixed:
        props.append(attr("subsetFamily:materialBind:familyType", "token", token("partition")))
    props.append(attr("physics:approximation", "token", token("convexDecomposition" if hulls else "convexHull")))
    if hulls:
        props += [attr("usdfracture:hulls:points", "point3f[]", cols["usdfracture:hulls:points"]),
                  attr("usdfracture:hulls:counts", "int[]", cols["usdfracture:hulls:counts"])]
    if has_physics:
        props.append(rel("material:binding:physics", binding["physics"]))
    props += [
        attr("physics:mass", "float", cols["physics:mass"]),
        attr("physics:centerOfMass", "point3f", cols["physics:centerOfMass"]),
        attr("physics:diagonalInertia", "float3", cols["physics:diagonalInertia"]),
        attr("physics:principalAxes", "quatf", cols["physics:principalAxes"]),
    ]
    apis = [*APIS, "UsdFractureHullsAPI"] if hulls else list(APIS)
    shard_fields = [("specifier", rep(crate.SPECIFIER, DEF, inlined=True)), ("typeName", token("Mesh")),
                    ("apiSchemas", w.token_list_op(apis))]
    if mixed:
        shard_fields.append(("primChildren", w.token_vector(["surface", "interior"])))
    shard_fields.append(("properties", w.token_vector([p[1] for p in props])))
    nodes = [(-1, None, False, PRIM, shard_fields), *props]
    if mixed:
        for name in ("surface", "interior"):
            sub = [
                attr("elementType", "token", token("face")),
                attr("familyName", "token", token("materialBind")),
                attr("indices", "int[]", cols[f"{name}.indices"]),
                rel("material:binding", binding[name]),
            ]
            here = len(nodes)
            nodes.append((0, name, False, PRIM, [
                ("specifier", rep(crate.SPECIFIER, DEF, inlined=True)), ("typeName", token("GeomSubset")),
                ("apiSchemas", w.token_list_op(["MaterialBindingAPI"])),
                ("properties", w.token_vector([p[1] for p in sub]))]))
            nodes.extend((here, *p[1:]) for p in sub)
    return nodes


def _write_group(w, holder: int, names: np.ndarray, template: list, members: np.ndarray) -> None:
    """The paths and specs of the shards ``members`` (g,) of one kind, their name tokens
    ``names`` (g,), from ``template`` (``_template``)."""
    g, m = len(members), len(template)
    local_parent = np.array([p for p, *_ in template], np.int64)
    elements = np.tile(np.array([0 if e is None else w.token(e) for _, e, *_ in template], np.int64), (g, 1))
    elements[:, 0] = names
    props = np.tile(np.array([p for _, _, p, *_ in template], bool), (g, 1))
    first = w.node_count  # the block's node indices: first + j * m + local
    base = first + np.arange(g, dtype=np.int64)[:, None] * m
    parents = np.where(local_parent[None, :] < 0, holder, base + np.maximum(local_parent, 0)[None, :])
    first = w.nodes(parents.reshape(-1), elements.reshape(-1), props.reshape(-1))
    for local, (_, _, _, spec_type, fields) in enumerate(template):
        columns = [(name, value if np.ndim(value) == 0 else value[members]) for name, value in fields]
        w.specs(first + np.arange(g, dtype=np.int64) * m + local, spec_type, columns)
