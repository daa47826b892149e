"""The bonds' ``PhysicsFixedJoint`` prims as a layer of their own, written as USD text directly.

OpenUSD's crate writer costs about 20 us per property spec, and a glued 10 000-shard asset has 57 000
joints of 7 specs each: 8 s to save, more than everything else in the build. The joints hold no
arrays, only a few numbers each, so they lose nothing as text, and formatting the text with numpy
takes a tenth of a second per 10 000 joints. The layer is sublayered by the asset's own (crate)
layer; the bond table itself (arrays) stays there.

Numbers are written with 9 significant digits, which round-trips every float32 exactly, so the
joints read back the same values a crate layer would hold.
"""
from __future__ import annotations

import numpy as np


def _f32(values) -> np.ndarray:
    """float32 values as text that reads back to the same float32 (``%.9g``)."""
    return np.char.mod("%.9g", np.asarray(values, dtype=np.float32).astype(np.float64))


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def joint_prims(shard_paths: list, pairs: np.ndarray, centroid: np.ndarray, force: np.ndarray,
                torque: np.ndarray) -> str:
    """The text of one ``PhysicsFixedJoint`` per bond: ``Bond_<k>`` joins ``shard_paths[pairs[k, 0]]``
    and ``[pairs[k, 1]]`` at ``centroid[k]`` (both bodies' frames), breaking at ``force[k]`` /
    ``torque[k]`` (stage units)."""
    width = max(5, len(str(len(pairs) - 1)))
    names = np.char.mod(f"Bond_%0{width}d", np.arange(len(pairs)))
    body = np.asarray(shard_paths, dtype=object)
    c = _f32(centroid).tolist()
    fs, ts = _f32(force).tolist(), _f32(torque).tolist()
    return "\n".join(
        f'def PhysicsFixedJoint "{n}"\n{{\n    rel physics:body0 = <{a}>\n    rel physics:body1 = <{b}>\n'
        f"    float physics:breakForce = {f}\n    float physics:breakTorque = {t}\n"
        f"    uniform bool physics:excludeFromArticulation = 1\n"
        f"    point3f physics:localPos0 = ({x}, {y}, {z})\n    point3f physics:localPos1 = ({x}, {y}, {z})\n}}\n"
        for n, a, b, f, t, (x, y, z) in zip(names.tolist(), body[pairs[:, 0]].tolist(), body[pairs[:, 1]].tolist(),
                                            fs, ts, c))


def joints_layer(metadata: dict, root: str, blocks: list, variant_set: str | None = None) -> str:
    """The text of a layer holding joint blocks under the fracture root ``root`` (a prim path):
    ``blocks`` [(variant name or None, names from the root down to the joints' scope, joint_prims
    text)]; with variant names they go into the root's ``variant_set``. metadata: layer metadata."""
    if variant_set is None:
        (_, below, text), = blocks
        inner = _nest(below, text)
    else:
        choices = "\n".join(f"{_quote(choice)} {{\n" + _indent(_nest(below, text), 4) + "\n}"
                             for choice, below, text in blocks)
        inner = f"variantSet {_quote(variant_set)} = {{\n" + _indent(choices, 4) + "\n}\n"
    body = _nest(root.strip("/").split("/"), inner)
    head = ["#usda 1.0", "("] + [f"    {k} = {_meta(v)}" for k, v in metadata.items()] + [")", ""]
    return "\n".join(head) + "\n" + body


def _meta(value) -> str:
    if isinstance(value, str):
        return _quote(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _indent(text: str, spaces: int) -> str:
    pad = " " * spaces
    return "\n".join(pad + line if line else line for line in text.rstrip("\n").split("\n"))


def _nest(names: list, inner: str) -> str:
    """``over`` prims ``names`` (outermost first) around ``inner``."""
    text = inner
    for name in reversed(names):
        text = f"over {_quote(name)}\n{{\n" + _indent(text, 4) + "\n}\n"
    return text
