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

#: each joint's properties, in the order they are listed
PROPERTIES = ("physics:body0", "physics:body1", "physics:breakForce", "physics:breakTorque",
              "physics:excludeFromArticulation", "physics:localPos0", "physics:localPos1")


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
    # the bodies: shard prims of this layer's path tree only (their specs are in the shard layers)
    bodies = list(dict.fromkeys(p for joints in blocks for p in joints.shard_paths))
    root_node = w.path(root)
    leaf = [Sdf.Path(p).name for p in bodies]
    first = w.nodes(np.full(len(bodies), root_node), w.tokens(leaf), np.zeros(len(bodies), bool))
    node_of = {p: first + k for k, p in enumerate(bodies)}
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
    position = w.scalars(VEC3F, joints.centroid)  # both bodies' frames: the shards have no transform
    columns = [
        (PRIM, [("specifier", rep(crate.SPECIFIER, DEF, inlined=True)), ("typeName", token("PhysicsFixedJoint")),
                ("properties", w.token_vector(PROPERTIES))]),
        (RELATIONSHIP, [uniform, ("targetPaths", w.path_list_ops(body_nodes[joints.pairs[:, 0]]))]),
        (RELATIONSHIP, [uniform, ("targetPaths", w.path_list_ops(body_nodes[joints.pairs[:, 1]]))]),
        (ATTRIBUTE, [("typeName", token("float")), ("default", crate.inline_floats(joints.force))]),
        (ATTRIBUTE, [("typeName", token("float")), ("default", crate.inline_floats(joints.torque))]),
        (ATTRIBUTE, [("typeName", token("bool")), uniform, ("default", rep(BOOL, 1, inlined=True))]),
        (ATTRIBUTE, [("typeName", token("point3f")), ("default", position)]),
        (ATTRIBUTE, [("typeName", token("point3f")), ("default", position)]),
    ]
    for local, (spec_type, fields) in enumerate(columns):
        w.specs(joint + local, spec_type, fields)
