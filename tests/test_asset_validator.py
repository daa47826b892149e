"""Stages as an asset pipeline sees them: NVIDIA's Omniverse asset validator (the rules pipelines
run: indexed primvars, crate performance, normals, kind, material binding, ...) finds nothing in
what ``build`` writes by default, for every kind of source."""
from __future__ import annotations

import logging

import pytest
import trimesh
from sources import cube_stage, prim_stage

import usdfracture as uf

av = pytest.importorskip("omni.asset_validator")


def issues_of(path):
    """[(severity name, rule name, message)] the validator reports for the stage at ``path``."""
    logging.getLogger("omni.asset_validator").setLevel(logging.WARNING)
    result = av.ValidationEngine().validate(str(path))
    return [(str(i.severity).split(".")[-1], i.rule.__name__ if i.rule else "?", i.message) for i in result.issues()]


def _sources(tmp_path):
    torus = tmp_path / "torus.obj"  # a mesh file: its Mesh is written by us, coplanar triangles share normals
    trimesh.creation.torus(1.0, 0.3).export(torus)
    box = tmp_path / "box.stl"
    trimesh.creation.box((1.0, 0.5, 0.3)).export(box)
    return {
        "cube": (cube_stage(tmp_path / "cube.usda"), {}),
        "sphere": (prim_stage(tmp_path / "sphere.usda", "Sphere"), {}),
        "torus_obj": (torus, {}),
        "box_stl_loose": (box, {"glue": False}),
        "cube_levels": (cube_stage(tmp_path / "cube.usda"), {"levels": 2, "chunks": 3}),
    }


@pytest.mark.parametrize("name", ["cube", "sphere", "torus_obj", "box_stl_loose", "cube_levels"])
def test_default_outputs_have_no_validator_issues(tmp_path, name):
    src, options = _sources(tmp_path)[name]
    summary = uf.build(str(src), 12, seed=1, **options)
    assert summary["out"].endswith(".fractured.usdc")
    assert issues_of(summary["out"]) == []


def test_flattened_and_packaged_outputs_have_no_validator_issues(tmp_path):
    src = cube_stage(tmp_path / "cube.usda")
    for out in ("flat.usdc", "shipped.usdz"):
        summary = uf.build(str(src), 12, seed=1, out=str(tmp_path / out), flatten=out.endswith(".usdc"))
        assert issues_of(summary["out"]) == []


def test_text_output_is_flagged_only_for_its_text_arrays(tmp_path):
    """``.usda`` is written only when asked for; the one rule it breaks is the one about large
    arrays in text, which is why the crate is the default."""
    src = cube_stage(tmp_path / "cube.usda")
    summary = uf.build(str(src), 12, seed=1, out=str(tmp_path / "text.usda"))
    rules = {rule for _, rule, _ in issues_of(summary["out"])}
    assert rules <= {"UsdAsciiPerformanceChecker"}
