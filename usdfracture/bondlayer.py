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

from dataclasses import dataclass

import numpy as np

INDENT = "    "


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


def _f32(values) -> np.ndarray:
    """float32 values as text that reads back to the same float32 (``%.9g``)."""
    return np.char.mod("%.9g", np.asarray(values, dtype=np.float32).astype(np.float64))


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


JOINTS_PER_WRITE = 20_000  #: joints formatted per piece of text written (bounds the memory the text takes)


def joint_prims(joints: Joints, depth: int, lo: int = 0, hi: int | None = None) -> str:
    """The text of one ``PhysicsFixedJoint`` per bond lo .. hi - 1 (default all), indented ``depth``
    levels."""
    hi = len(joints.pairs) if hi is None else hi
    width = max(5, len(str(len(joints.pairs) - 1)))
    names = np.char.mod(f"Bond_%0{width}d", np.arange(lo, hi))
    body = np.asarray(joints.shard_paths, dtype=object)
    pairs = joints.pairs[lo:hi]
    c = _f32(joints.centroid[lo:hi]).tolist()
    fs, ts = _f32(joints.force[lo:hi]).tolist(), _f32(joints.torque[lo:hi]).tolist()
    p, q = INDENT * depth, INDENT * (depth + 1)
    return "".join(
        f'{p}def PhysicsFixedJoint "{n}"\n{p}{{\n{q}rel physics:body0 = <{a}>\n{q}rel physics:body1 = <{b}>\n'
        f"{q}float physics:breakForce = {f}\n{q}float physics:breakTorque = {t}\n"
        f"{q}uniform bool physics:excludeFromArticulation = 1\n"
        f"{q}point3f physics:localPos0 = ({x}, {y}, {z})\n{q}point3f physics:localPos1 = ({x}, {y}, {z})\n{p}}}\n"
        for n, a, b, f, t, (x, y, z) in zip(names.tolist(), body[pairs[:, 0]].tolist(), body[pairs[:, 1]].tolist(),
                                            fs, ts, c))


def write_joints_layer(stream, metadata: dict, root: str, blocks: list, variant_set: str | None = None) -> None:
    """Write to ``stream`` (text) a layer holding the ``Joints`` of ``blocks`` under the fracture root
    ``root`` (a prim path), each in ``over`` prims of its scope; with variant names (``variant_set``
    given) they go into that variant set of the root. metadata: layer metadata."""
    head = ["#usda 1.0", "("] + [f"{INDENT}{k} = {_meta(v)}" for k, v in metadata.items()] + [")", ""]
    write = stream.write
    write("\n".join(head) + "\n")
    path = root.strip("/").split("/")
    out: list = []
    depth = _open(out, path, 0)
    if variant_set is not None:
        out.append(f"{INDENT * depth}variantSet {_quote(variant_set)} = {{\n")
        depth += 1
    for joints in blocks:
        if variant_set is not None:
            out.append(f"{INDENT * depth}{_quote(joints.variant)} {{\n")
        inner = _open(out, list(joints.scope), depth + (variant_set is not None))
        write("".join(out))
        out.clear()
        for lo in range(0, len(joints.pairs), JOINTS_PER_WRITE):
            write(joint_prims(joints, inner, lo, lo + JOINTS_PER_WRITE))
        _close(out, len(joints.scope), inner)
        if variant_set is not None:
            out.append(f"{INDENT * depth}}}\n")
    if variant_set is not None:
        depth -= 1
        out.append(f"{INDENT * depth}}}\n")
    _close(out, len(path), depth)
    write("".join(out))


def _open(out: list, names: list, depth: int) -> int:
    """Append the openings of ``over`` prims ``names`` (outermost first) at ``depth``; returns the
    depth inside them."""
    for name in names:
        out.append(f"{INDENT * depth}over {_quote(name)}\n{INDENT * depth}{{\n")
        depth += 1
    return depth


def _close(out: list, count: int, depth: int) -> None:
    for k in range(count):
        out.append(f"{INDENT * (depth - k - 1)}}}\n")


def _meta(value) -> str:
    if isinstance(value, str):
        return _quote(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)
