"""The layers an output keeps beside it (its joints and its shards), named after the whole output
file name, and the removal of those a rebuild no longer writes.

``v.usdc`` keeps ``v.usdc.bonds.usdc`` and ``v.usdc.shards-0001.usdc``...: the output's full
name, extension included, is the prefix, so two outputs of one stem (``v.usdc``, ``v.usda``) never
share a layer, a listing shows each output's layers right after it, and the name says which file
composes it. A build removes only layers named after its own output, and the layers of the
older stem naming (``v.bonds.usdc``, ``v.bonds.usda``, ``v.shards-0001.usdc``, shared by every
output of the stem ``v``) only when no other layer of that stem beside it still sublayers them.
"""
from __future__ import annotations

import glob
import os
import re

from ..errors import InputError

#: a sidecar's name: its owner's file name, then what it holds
_SIDECAR = re.compile(r"^(?P<owner>.+)\.(?:bonds|shards-\d{4})\.usd[ac]$")
_LAYER_EXTENSIONS = (".usdc", ".usda", ".usd")


def bonds_layer_name(out: str) -> str:
    """``cube.fractured.usdc`` -> ``cube.fractured.usdc.bonds.usdc``: the joints' layer beside it."""
    return os.path.basename(out) + ".bonds.usdc"


def shard_layer_name(out: str, k: int) -> str:
    """``cube.fractured.usdc`` -> ``cube.fractured.usdc.shards-0001.usdc``: the k-th layer of shards
    of ``out`` (k from 1; ``shardspecs.SHARDS_PER_LAYER`` shards each)."""
    return os.path.basename(out) + f".shards-{k:04d}.usdc"


def check_not_a_sidecar(out: str) -> None:
    """Refuse an output path that is the joints or shard layer of another output beside it (the
    build would overwrite what that output composes)."""
    m = _SIDECAR.match(os.path.basename(out))
    if m is None:
        return
    folder = os.path.dirname(os.path.abspath(out))
    owner = m.group("owner")
    old_owners = [] if os.path.splitext(owner)[1] else [owner + ext for ext in _LAYER_EXTENSIONS]
    for name in [owner] + old_owners:
        path = os.path.join(folder, name)
        if os.path.isfile(path) and os.path.basename(out) in (_sublayers(path) or ()):
            raise InputError(f"-o {out}: that file is a layer {name} composes; choose another output name")


def remove_stale(out: str, written: list) -> None:
    """Remove the layers beside ``out`` named after it that this build did not write (``written``:
    file names), and the old-style layers of its stem that no other layer of that stem beside it
    sublayers. Call after ``out`` is saved."""
    folder = os.path.dirname(os.path.abspath(out))
    name = os.path.basename(out)
    mine = [bonds_layer_name(out), *_matching(folder, glob.escape(name) + ".shards-[0-9][0-9][0-9][0-9].usdc")]
    for layer in mine:
        if layer not in written and os.path.exists(os.path.join(folder, layer)):
            os.remove(os.path.join(folder, layer))
    stem = os.path.splitext(name)[0]
    old = [stem + ".bonds.usdc", stem + ".bonds.usda",
           *_matching(folder, glob.escape(stem) + ".shards-[0-9][0-9][0-9][0-9].usdc")]
    old = [layer for layer in old if layer not in written and os.path.exists(os.path.join(folder, layer))]
    if not old:
        return
    kept = set()
    for ext in _LAYER_EXTENSIONS:
        other = os.path.join(folder, stem + ext)
        if ext != os.path.splitext(name)[1].lower() and os.path.isfile(other):
            kept |= set(_sublayers(other) or ())
    for layer in old:
        if layer not in kept:
            os.remove(os.path.join(folder, layer))


def _matching(folder: str, pattern: str) -> list:
    return sorted(os.path.basename(p) for p in glob.glob(os.path.join(glob.escape(folder), pattern)))


def _sublayers(path: str) -> list | None:
    """The sublayer paths of the layer at ``path`` (its metadata only), or None if it is not one."""
    from pxr import Sdf

    try:
        layer = Sdf.Layer.OpenAsAnonymous(path, metadataOnly=True)
    except Exception:  # not a layer OpenUSD reads: it sublayers nothing of ours
        return None
    return None if layer is None else [p.replace("\\", "/").removeprefix("./") for p in layer.subLayerPaths]
