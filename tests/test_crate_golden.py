"""The crate layers of a few small builds, byte for byte the committed ones (``tests/golden/``).

A change that moves one byte of the joints or shard layers fails here; when it is intended,
regenerate with ``.venv/bin/python tests/cratebuilds.py`` and review ``git diff tests/golden/*.usda``.
"""
from __future__ import annotations

import pytest
from cratebuilds import CASES, CRATE_LAYERS, build_case, golden_path, text


@pytest.mark.parametrize("name", list(CASES))
def test_crate_layers_are_the_committed_bytes(tmp_path, name):
    layers = build_case(name, tmp_path)
    for suffix in CRATE_LAYERS:
        golden = golden_path(name, suffix)
        ours = layers[suffix].read_bytes()
        if ours != golden.read_bytes():
            import difflib

            diff = "".join(list(difflib.unified_diff(golden.with_suffix(".usda").read_text().splitlines(True),
                                                     text(layers[suffix]).splitlines(True), "golden", "built"))[:40])
            pytest.fail(f"{name}{suffix}: {len(ours)} bytes, not the committed {golden.stat().st_size} "
                        f"(tests/cratebuilds.py regenerates them); the text differs by:\n{diff or '(nothing)'}")


@pytest.mark.parametrize("name", list(CASES))
def test_committed_text_is_the_committed_layer(name):
    """Each committed ``.usda`` is OpenUSD's text of its ``.usdc`` (regenerated together)."""
    for suffix in CRATE_LAYERS:
        golden = golden_path(name, suffix)
        assert golden.with_suffix(".usda").read_text() == text(golden), golden


def test_golden_layers_hold_every_kind_of_shard():
    shards = "".join(golden_path(name, ".shards-0001.usda").read_text() for name in CASES)
    joints = "".join(golden_path(name, ".bonds.usda").read_text() for name in CASES)
    for what in ('interpolation = "uniform"', 'interpolation = "faceVarying"', "primvars:normals:indices",
                 'def GeomSubset "interior"', "UsdFractureHullsAPI", "material:binding:physics",
                 'variantSet "pattern"'):
        assert what in shards, what
    assert 'variantSet "pattern"' in joints and 'def PhysicsFixedJoint "Bond_00000"' in joints
