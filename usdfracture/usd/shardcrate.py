"""The layer of a ``ShardBlock`` written straight to crate (``crate.CrateWriter``): the specs
``shardtable.SHARD_PROPERTIES`` lists, a planar shard one Mesh, a detailed one an Xform body with a
render Mesh and a guide collider Mesh; ``tests/sdfshards.py`` writes the same specs through ``Sdf``
from the same table, and the crate tests hold the two to each other.

Each source of values (``shardtable.shard_sources``, of the render and of the collider mesh data)
is written for every shard that carries it at once, and the shards are grouped by their
``ShardKind`` (normals indexed or not, both materials or one, convex or hull-decomposed), each
group's specs and paths made as arrays from one template.
"""
from __future__ import annotations

import numpy as np

from . import crate
from .crate import ATTRIBUTE, DEF, FLOAT, PRIM, QUATF, RELATIONSHIP, UNIFORM, rep
from .shardspecs import ShardBlock, ShardParent
from .shardtable import PARTS, PerShard, properties_of, shard_kinds, shard_sources

_UNIFORM = ("variability", rep(crate.VARIABILITY, UNIFORM, inlined=True))
#: whose mesh data a part's values come from: the collider's for the collider, the render mesh's else
_OWNER = {"m": "render", "b": "render", "r": "render", "s": "render", "c": "collider"}


def write_block_crate(block: ShardBlock, parent: ShardParent, metadata: dict, path: str) -> str:
    """Write ``block``'s shards into a crate layer of their own at ``path``; returns the path.
    metadata: the asset layer's (upAxis, metersPerUnit, kilogramsPerUnit)."""
    from pxr import Sdf

    w = crate.CrateWriter()
    inner = Sdf.Path(parent.path)
    if parent.variant_set:
        inner = inner.AppendVariantSelection(parent.variant_set, parent.variant)
    holders = _holders(block, str(inner))
    nodes = w.overs({path: [block.names[i] for i in members] for path, members in holders.items()}, metadata)
    targets = {name: w.path(target) for name, target in (
        ("interior", block.interior), ("surface", block.surface), ("physics", block.physics)) if target}
    physics = block.physics is not None
    top = "m" if block.collider is None else "b"
    body = block.chunks is None
    render_kinds = shard_kinds(block.data, block.convex, physics, body)
    collider_kinds = render_kinds if block.collider is None else shard_kinds(block.collider, block.convex, physics,
                                                                             body)
    groups = list(zip(render_kinds, collider_kinds))
    members_of = {key: np.flatnonzero([g == key for g in groups]) for key in sorted(set(groups))}
    readers = {}  # (owner, source) -> the shards carrying a property that reads it
    for key, members in members_of.items():
        for owner, source in _sources_read(top, key):
            readers.setdefault((owner, source), set()).update(members.tolist())
    columns = {owner: _columns(w, shard_sources(data, block), {s: m for (o, s), m in readers.items() if o == owner},
                               len(block.names))
               for owner, data in (("render", block.data), ("collider", block.collider)) if data is not None}
    names = w.tokens(block.names)
    for key, members in members_of.items():
        template = _template(w, top, key, columns, targets)
        for holder, shards in holders.items():
            mine = np.intersect1d(members, shards)
            if len(mine):
                _write_group(w, nodes[holder], names[mine], template, mine)
    w.save(path)
    return path


def _holders(block: ShardBlock, inner: str) -> dict:
    """{prim or variant path: (m,) the block's shards under it}: all under ``inner``, or each under
    its chunk's Xform there (chunks in the order first named)."""
    if block.chunks is None:
        return {inner: np.arange(len(block.names))}
    out = {}
    for i, chunk in enumerate(block.chunks):
        out.setdefault(f"{inner}/{chunk}", []).append(i)
    return {path: np.array(members, np.int64) for path, members in out.items()}


def _walk(part: str, key: tuple, subset: str | None = None):
    """(part, its kind, subset name) of prim ``part`` and its children, depth first, for a shard
    whose render and collider kinds are ``key``."""
    kind = key[1] if part == "c" else key[0]
    yield part, kind, subset
    for child, child_part in PARTS[part].children(kind):
        yield from _walk(child_part, key, child)


def _sources_read(top: str, key: tuple) -> set:
    """{(owner, source name)} the properties of a shard of ``key`` read."""
    out = set()
    for part, kind, subset in _walk(top, key):
        out |= {(_OWNER[part], source) for _, source, _ in properties_of(part, kind, subset) if source}
    return out


def _columns(w, sources: dict, readers: dict, k: int) -> dict:
    """The values the k shards carry, written: {source name: (k,) uint64 reps (0 for a shard that
    does not carry it)}, in the order of ``sources``, for those some shard reads (``readers``
    {source: shard indices})."""
    cols = {}
    for name, source in sources.items():
        if not readers.get(name):
            continue
        members = np.array(sorted(readers[name]), np.int64)
        if isinstance(source, PerShard):
            cols[name] = _per_shard(w, source) if source.value_type is not None else source.values
            continue
        out = np.zeros(k, np.uint64)
        if len(members) == k:
            out[:] = w.arrays(source.value_type, source.flat, source.starts)
        else:
            rows, run = crate.segments(source.starts, members)
            out[members] = w.arrays(source.value_type, source.flat[rows], run)
        cols[name] = out
    return cols


def _per_shard(w, source: PerShard) -> np.ndarray:
    """(k,) reps of one value per shard: floats inlined, vectors and quaternions written back to back."""
    if source.value_type == FLOAT:
        return crate.inline_floats(source.values)
    values = np.asarray(source.values)
    if source.value_type == QUATF:  # (w, x, y, z) -> GfQuatf's memory order (i, j, k, real)
        values = values[:, [1, 2, 3, 0]]
    return w.scalars(source.value_type, values)


def _template(w, top: str, key: tuple, columns: dict, targets: dict) -> list:
    """The nodes of one kind of shard (``key``: its render and collider kinds), depth first:
    [(local parent (-1: the holder), name, is property, spec type, fields [(field, scalar rep or
    (k,) reps)])]; the first is the shard."""
    token = w.token_rep
    binding = {name: w.path_list_op([node]) for name, node in targets.items()}
    nodes = []

    def prim(parent: int, name, part: str, subset: str | None) -> None:
        kind = key[1] if part == "c" else key[0]
        cols = columns[_OWNER[part]]
        # tokens are numbered as first asked for, so the order they are asked in is part of the
        # bytes: each property's value and interpolation before its type, the properties before
        # the prim's own fields, a child after its parent
        here = len(nodes)
        props = properties_of(part, kind, subset)
        specs = []
        for p, source, value in props:
            if p.type_name == "rel":
                target = binding[value] if source is None else np.array([binding[t] for t in cols[source]], np.uint64)
                specs.append((here, p.name, True, RELATIONSHIP, [_UNIFORM, ("targetPaths", target)]))
                continue
            default = token(value) if source is None else cols[source]
            interpolation = None if p.interpolation is None else token(p.interpolation(kind))
            fields = [("typeName", token(p.type_name))]
            if p.uniform:
                fields.append(_UNIFORM)
            fields.append(("default", default))
            if interpolation is not None:
                fields.append(("interpolation", interpolation))
            specs.append((here, p.name, True, ATTRIBUTE, fields))
        children = PARTS[part].children(kind)
        fields = [("specifier", rep(crate.SPECIFIER, DEF, inlined=True)), ("typeName", token(PARTS[part].type_name)),
                  ("apiSchemas", w.token_list_op(PARTS[part].apis(kind)))]
        if children:
            fields.append(("primChildren", w.token_vector([child for child, _ in children])))
        fields.append(("properties", w.token_vector([p.name for p, _, _ in props])))
        nodes.append((parent, name, False, PRIM, fields))
        nodes.extend(specs)
        for child, child_part in children:
            prim(here, child, child_part, child)

    prim(-1, None, top, None)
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
