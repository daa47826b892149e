"""Small deterministic builds whose crate layers (the joints and the shards, planar and detailed,
which usdfracture writes itself) are committed under ``tests/golden/`` with their text, and compared
byte for byte by ``test_crate_golden.py``.

When a change to the layers is intended, regenerate them and review the text diff:

    .venv/bin/python tests/cratebuilds.py      # rewrites tests/golden/*.usdc and *.usda
    git diff tests/golden/*.usda
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(__file__))

GOLDEN = Path(__file__).parent / "golden"
EXAMPLE = Path(__file__).parent.parent / "examples" / "cube.usda"
#: case: (source, build options); together they hold every kind of shard the crate writer groups
#: (one material or both, flat, indexed or face-varying normals, convex or hull-decomposed),
#: with a physics material or without, under the fracture root or in the ``pattern`` variants
CASES = {
    "cube": ("cube", dict(n=12, seed=0)),
    "cube_variants": ("cube", dict(n=5, seed=1, variants=2)),
    "lblock": ("lblock", dict(n=8, seed=2)),
    "sphere": ("sphere", dict(n=6, seed=3, resolution=12)),
    "cube_noise": ("cube", dict(n=4, seed=4, noise=0.1, noise_resolution=0.3)),  # Xform bodies, render and collider
}
#: the layers of one build that usdfracture's crate writer writes (suffixes of the output name)
CRATE_LAYERS = (".bonds.usdc", ".shards-0001.usdc")


def source(kind: str, folder: Path) -> str:
    """The source layer of a case (written to ``folder`` unless it is the example cube)."""
    from sources import l_block_mesh, mesh_stage, prim_stage

    if kind == "cube":
        return str(EXAMPLE)
    if kind == "lblock":
        return str(mesh_stage(folder / "lblock.usda", l_block_mesh()))
    if kind == "sphere":
        return str(prim_stage(folder / "sphere.usda", "Sphere"))
    raise ValueError(f"no source {kind!r}")


def build_case(name: str, folder: Path) -> dict:
    """Build case ``name`` into ``folder`` (Delaunay by Qhull: the engines order a cell's polygon
    vertices differently). Returns {layer suffix: path} of the whole output (``""``: the output)."""
    import usdfracture as uf

    kind, options = CASES[name]
    out = folder / f"{name}.usdc"
    uf.build(source(kind, folder), out=str(out), engine="qhull", **options)
    return {suffix: Path(f"{out}{suffix}") for suffix in ("", *CRATE_LAYERS)}


def text(path) -> str:
    """A layer's text as OpenUSD writes it."""
    from pxr import Sdf

    return Sdf.Layer.OpenAsAnonymous(str(path)).ExportToString()


def golden_path(name: str, suffix: str) -> Path:
    return GOLDEN / f"{name}{suffix}"


def regenerate() -> None:
    import shutil
    import tempfile

    GOLDEN.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name in CASES:
            layers = build_case(name, Path(tmp))
            for suffix in CRATE_LAYERS:
                target = golden_path(name, suffix)
                shutil.copyfile(layers[suffix], target)
                target.with_suffix(".usda").write_text(text(target))
                print(target, target.stat().st_size, "bytes")


if __name__ == "__main__":
    regenerate()
