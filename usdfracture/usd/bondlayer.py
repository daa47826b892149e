"""The bonds' ``PhysicsFixedJoint`` prims as a crate layer of their own, written from arrays
(``crate.CrateWriter``).

A glued 10 000-shard asset has 57 000 joints of 7 property specs each, and through ``Sdf`` and
OpenUSD's crate writer the cost of a layer is its spec count; here each property of every joint is
one column, written at once (figures: docs/benchmarks.md). The layer is sublayered by the asset's
own layer; the bond table itself (arrays) stays there.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import crate
from .crate import ATTRIBUTE, BOOL, DEF, PRIM, RELATIONSHIP, UNIFORM, VEC3F, rep

@dataclass(frozen=True)
class JointProperty:
    """One property of every joint: name, USD type (``rel``: a relationship), source: what its values
    are (``body0``/``body1``: the bodies' paths, ``force``/``torque``: the break limits, ``centroid``:
    the shared face's centroid in both bodies' frames, the shards having no transform of their own),
    or None for the constant ``value``; uniform: its variability."""

    name: str
    type_name: str
    source: str | None = None
    value: object = None
    uniform: bool = False


#: what a joint carries, in the order its properties are listed
JOINT_PROPERTIES = (
    JointProperty("physics:body0", "rel", "body0"),
    JointProperty("physics:body1", "rel", "body1"),
    JointProperty("physics:breakForce", "float", "force"),
    JointProperty("physics:breakTorque", "float", "torque"),
    JointProperty("physics:excludeFromArticulation", "bool", value=True, uniform=True),
    JointProperty("physics:localPos0", "point3f", "centroid"),
    JointProperty("physics:localPos1", "point3f", "centroid"),
)
PROPERTIES = tuple(p.name for p in JOINT_PROPERTIES)


@dataclass(frozen=True)
class Joints:
    """The joints of one pattern: ``Bond_<k>`` joins ``shard_paths[pairs[k, 0]]`` and
    ``[pairs[k, 1]]`` at ``centroid[k]`` (k, 3) (both bodies' frames), breaking at ``force[k]`` /
    ``torque[k]`` (stage units). ``scope``: the prim names from the fracture root (or the
    pattern's variant) down to the joints' parent; ``variant``: the pattern's variant name or None."""

    shard_paths: list
    pairs: np.ndarray
    centroid: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    scope: tuple = ("Bonds",)
    variant: str | None = None


def bond_names(count: int) -> list:
    """``Bond_00007``: zero-padded to at least 5 digits, to the width of the largest index."""
    width = max(5, len(str(count - 1)))
    return [f"Bond_{k:0{width}d}" for k in range(count)]


def write_joints_layer(path: str, metadata: dict, root: str, blocks: list, variant_set: str | None = None) -> None:
    """Write to ``path`` a crate layer holding the ``Joints`` of ``blocks`` under the fracture root
    ``root`` (a prim path), each in ``over`` prims of its scope; with ``variant_set`` given, each in
    its variant (``Joints.variant``) of that set on the root. metadata: layer metadata."""
    from pxr import Sdf

    w = crate.CrateWriter()
    scopes, names = [], []
    for joints in blocks:
        where = Sdf.Path(root)
        if variant_set is not None:
            where = where.AppendVariantSelection(variant_set, joints.variant)
        for name in joints.scope:
            where = where.AppendChild(name)
        scopes.append(str(where))
        names.append(bond_names(len(joints.pairs)))
    nodes = w.overs(dict(zip(scopes, names)), metadata)
    # the bodies: prims of this layer's path tree only (their specs are in the shard layers)
    bodies = list(dict.fromkeys(p for joints in blocks for p in joints.shard_paths))
    root_node = w.path(root)
    if all(str(Sdf.Path(p).GetParentPath()) == root for p in bodies):
        first = w.nodes(np.full(len(bodies), root_node), w.tokens([Sdf.Path(p).name for p in bodies]),
                        np.zeros(len(bodies), bool))
        node_of = {p: first + k for k, p in enumerate(bodies)}
    else:  # chunks and their leaves: a path tree, made prefix by prefix
        node_of = {p: w.path(p) for p in bodies}
    for joints, scope, joint_names in zip(blocks, scopes, names):
        _write_joints(w, nodes[scope], joints, joint_names, np.array([node_of[p] for p in joints.shard_paths]))
    w.save(path)


def _write_joints(w, parent: int, joints: Joints, names: list, body_nodes: np.ndarray) -> None:
    """One ``PhysicsFixedJoint`` per bond under node ``parent``: its paths and specs as columns."""
    k, m = len(names), 1 + len(PROPERTIES)
    token, uniform = w.token_rep, ("variability", rep(crate.VARIABILITY, UNIFORM, inlined=True))
    elements = np.empty((k, m), np.int64)
    elements[:, 0] = w.tokens(names)
    elements[:, 1:] = w.tokens(PROPERTIES)[None, :]
    props = np.ones((k, m), bool)
    props[:, 0] = False
    first = w.node_count
    parents = np.empty((k, m), np.int64)
    parents[:, 0] = parent
    parents[:, 1:] = (first + np.arange(k, dtype=np.int64) * m)[:, None]
    first = w.nodes(parents.reshape(-1), elements.reshape(-1), props.reshape(-1))
    joint = first + np.arange(k, dtype=np.int64) * m
    # values are written in the order they are first needed (the centroids first), tokens as first named
    values = {"centroid": w.scalars(VEC3F, joints.centroid)}
    make = {"body0": lambda: w.path_list_ops(body_nodes[joints.pairs[:, 0]]),
            "body1": lambda: w.path_list_ops(body_nodes[joints.pairs[:, 1]]),
            "force": lambda: crate.inline_floats(joints.force), "torque": lambda: crate.inline_floats(joints.torque)}
    columns = [(PRIM, [("specifier", rep(crate.SPECIFIER, DEF, inlined=True)), ("typeName", token("PhysicsFixedJoint")),
                       ("properties", w.token_vector(PROPERTIES))])]
    for p in JOINT_PROPERTIES:
        if p.source is not None and p.source not in values:
            values[p.source] = make[p.source]()
        if p.type_name == "rel":
            columns.append((RELATIONSHIP, [uniform, ("targetPaths", values[p.source])]))
            continue
        fields = [("typeName", token(p.type_name))]
        if p.uniform:
            fields.append(uniform)
        fields.append(("default", values[p.source] if p.source else _constant(p.value)))
        columns.append((ATTRIBUTE, fields))
    for local, (spec_type, fields) in enumerate(columns):
        w.specs(joint + local, spec_type, fields)


def _constant(value) -> int:
    """The inlined rep of a constant joint value (a bool)."""
    if isinstance(value, bool):
        return rep(BOOL, int(value), inlined=True)
    raise TypeError(f"no inlined rep for {value!r}")
