"""The shard specs written through OpenUSD's own ``Sdf`` API from ``shardtable.SHARD_PROPERTIES``: the
oracle the crate writer (``shardcrate``) is compared against, spec for spec."""
from __future__ import annotations

import numpy as np

from usdfracture.usd.crate import FLOAT, INT, QUATF, VEC2F, VEC3F
from usdfracture.usd.shardspecs import ShardBlock, ShardParent, parent_spec_in
from usdfracture.usd.shardtable import PARTS, Ragged, properties_of, shard_kinds, shard_sources


def author_block(holder_spec, block: ShardBlock) -> None:
    """The specs of ``block``'s shards under ``holder_spec`` (an ``Sdf.PrimSpec``), as
    ``shardtable.SHARD_PROPERTIES`` lists them: a planar shard one Mesh, a detailed one an Xform
    body with a render Mesh and a guide collider Mesh. The hot loop: every value is cut from the
    block's flat arrays, each attribute one ``Sdf.AttributeSpec`` with its default."""
    from pxr import Sdf

    planar = block.collider is None
    physics = block.physics is not None
    render = _Values(block.data, block, shard_kinds(block.data, block.convex, physics))
    collider = render if planar else _Values(block.collider, block, shard_kinds(block.collider, block.convex, physics))
    values = {"m": render, "b": render, "r": render, "c": collider}
    targets = {name: [Sdf.Path(path)] for name, path in (
        ("interior", block.interior), ("surface", block.surface), ("physics", block.physics)) if path}
    writer = _PrimWriter(targets)
    top = "m" if planar else "b"
    for i, name in enumerate(block.names):
        writer.prim(holder_spec, name, top, None, i, values)


class _Values:
    """The sources (``shardtable.shard_sources``) and kinds of one mesh data of a block."""

    def __init__(self, data, block: ShardBlock, kinds: list):
        self.sources = shard_sources(data, block)
        self.kinds = kinds


class _PrimWriter:
    """Sdf specs of shard prims from the table: each (part, kind)'s properties resolved once."""

    def __init__(self, targets: dict):
        from pxr import Sdf, Vt

        self._targets = targets
        self._plans = {}
        self._api_ops = {}
        self._arrays = {VEC3F: Vt.Vec3fArray.FromNumpy, VEC2F: Vt.Vec2fArray.FromNumpy,
                        INT: lambda a: Vt.IntArray.FromNumpy(np.ascontiguousarray(a, np.int32))}
        self._sdf = Sdf

    def _plan(self, part: str, kind, subset):
        key = part, kind, subset
        if key not in self._plans:
            T = self._sdf.ValueTypeNames
            rows = []
            for p, source, value in properties_of(part, kind, subset):
                type_name = None if p.type_name == "rel" else T.Find(p.type_name)
                variability = self._sdf.VariabilityUniform if p.uniform else self._sdf.VariabilityVarying
                interpolation = p.interpolation(kind) if p.interpolation else None
                rows.append((p.name, type_name, variability, interpolation, source, value))
            apis = tuple(PARTS[part].apis(kind))
            if apis not in self._api_ops:
                self._api_ops[apis] = self._sdf.TokenListOp.Create(prependedItems=list(apis))
            self._plans[key] = (PARTS[part].type_name, self._api_ops[apis], rows, PARTS[part].children(kind))
        return self._plans[key]

    def prim(self, parent_spec, name: str, part: str, subset, i: int, values: dict) -> None:
        Sdf = self._sdf
        own = values.get(part, values["m"])
        type_name, apis, rows, children = self._plan(part, own.kinds[i], subset)
        spec = Sdf.PrimSpec(parent_spec, name, Sdf.SpecifierDef, type_name)
        spec.SetInfo("apiSchemas", apis)
        for prop, sdf_type, variability, interpolation, source, value in rows:
            if sdf_type is None:  # a relationship: to a fixed target, or one chosen per shard
                target = self._targets[value if source is None else own.sources[source].values[i]]
                Sdf.RelationshipSpec(spec, prop, False).targetPathList.explicitItems = target
                continue
            a = Sdf.AttributeSpec(spec, prop, sdf_type, variability)
            a.default = value if source is None else self._value(own.sources[source], i)
            if interpolation is not None:
                a.SetInfo("interpolation", interpolation)
        for child, child_part in children:
            self.prim(spec, child, child_part, child, i, {**values, "s": own})

    def _value(self, source, i: int):
        from pxr import Gf

        if isinstance(source, Ragged):
            return self._arrays[source.value_type](source.flat[source.starts[i]:source.starts[i + 1]])
        v = source.values[i]
        if source.value_type == FLOAT:
            return float(v)
        return Gf.Quatf(*v.tolist()) if source.value_type == QUATF else Gf.Vec3f(*v.tolist())


def write_block_layer(block: ShardBlock, holder: ShardParent, metadata: dict, path: str) -> str:
    """Write ``block``'s shards into a crate layer of their own at ``path`` (run in a worker process);
    returns the path. metadata: the asset layer's (upAxis, metersPerUnit, kilogramsPerUnit)."""
    from pxr import Sdf

    layer = Sdf.Layer.CreateAnonymous(".usdc")
    for key, value in metadata.items():
        layer.pseudoRoot.SetInfo(key, value)
    with Sdf.ChangeBlock():
        author_block(parent_spec_in(layer, holder), block)
    if not layer.Export(path):
        raise OSError(f"could not write {path}")
    return path
