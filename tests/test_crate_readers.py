"""Other readers read every kind of layer usdfracture writes as they read OpenUSD's own crate of
the same layer: tinyusdz (an independent C++ crate reader) always, and the oldest usd-core the
project declares (``pyproject.toml``: 25.5) when ``USDFRACTURE_FLOOR_PYTHON`` names a Python that
has it, e.g.::

    python3.11 -m venv /tmp/floor && /tmp/floor/bin/pip install usd-core==25.5
    USDFRACTURE_FLOOR_PYTHON=/tmp/floor/bin/python .venv/bin/python -m pytest tests/test_crate_readers.py
"""
from __future__ import annotations

import json
import os
import subprocess
import textwrap

import numpy as np
import pytest
from cratebuilds import CASES, EXAMPLE, build_case

#: builds beyond the golden ones, for the layers the crate writer does not write: rough cut faces
#: (their shards are written through Sdf into the output layer) and one flattened file
MORE = {"noise": dict(n=4, seed=0, noise=0.05), "flat": dict(n=5, seed=0, flatten=True)}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    """{build: [every .usdc layer of its output: (ours, OpenUSD's copy of the same specs)]}."""
    import usdfracture as uf
    from pxr import Sdf

    folder = tmp_path_factory.mktemp("readers")
    mains = {name: build_case(name, folder)[""] for name in CASES}
    for name, options in MORE.items():
        mains[name] = folder / f"{name}.usdc"
        uf.build(str(EXAMPLE), out=str(mains[name]), engine="qhull", **options)
    out = {}
    for name, main in mains.items():
        out[name] = []
        for path in sorted(folder.glob(f"{name}.usdc*")):
            copy = folder / "openusd" / path.name
            copy.parent.mkdir(exist_ok=True)
            assert Sdf.Layer.FindOrOpen(str(path)).Export(str(copy))
            out[name].append((path, copy))
    return out


def test_every_kind_of_layer_is_met(outputs):
    kinds = {path.name[len(f"{name}.usdc"):] or "output" for name, pairs in outputs.items() for path, _ in pairs}
    assert kinds == {"output", ".bonds.usdc", ".shards-0001.usdc", ".shards-0002.usdc"}  # 0002: a variant's
    assert len(outputs["flat"]) == 1 and len(outputs["cube"]) == 3


def _specs_of_type(path, type_name) -> int:
    from pxr import Sdf

    layer, count = Sdf.Layer.FindOrOpen(str(path)), []
    layer.Traverse("/", lambda p: count.append(1) if p.IsPrimPath() and getattr(
        layer.GetPrimAtPath(p), "typeName", "") == type_name else None)
    return len(count)


@pytest.mark.parametrize("name", [*CASES, *MORE])
def test_tinyusdz_reads_them_as_openusd_copies(outputs, name):
    """tinyusdz's text of each layer is its text of OpenUSD's copy, and holds every Mesh, subset
    and joint; where the shards are not in variants, their arrays are the ones OpenUSD reads."""
    import tinyusdz
    from pxr import Sdf

    for ours, theirs in outputs[name]:
        text = tinyusdz.load(str(ours)).export_to_string()
        assert text == tinyusdz.load(str(theirs)).export_to_string(), ours.name
        for type_name in ("Mesh", "GeomSubset", "PhysicsFixedJoint"):
            assert text.count(f'def {type_name} "') == _specs_of_type(ours, type_name), (ours.name, type_name)
    shards = [p for p, _ in outputs[name] if p.name.endswith(".shards-0001.usdc")]
    if not shards or "variants" in name:  # tinyusdz's traversal does not enter variants (their text is compared)
        return
    stage, layer = tinyusdz.load(str(shards[0])), Sdf.Layer.FindOrOpen(str(shards[0]))
    meshes = []

    def visit(prim, path, depth) -> bool:
        if prim.type_name == "Mesh":
            meshes.append((path, prim))
        return True  # go on

    stage.visit_prims(visit)
    assert len(meshes) == _specs_of_type(shards[0], "Mesh")
    for path, mesh in meshes:
        spec = layer.GetPrimAtPath(path)
        for attr in ("points", "faceVertexCounts", "faceVertexIndices", "primvars:st:indices", "primvars:normals"):
            if attr not in spec.attributes:  # a detailed shard's guide collider has no texture coordinates
                assert mesh.get_attribute(attr) is None, f"{path}.{attr}"
                continue
            np.testing.assert_array_equal(np.asarray(mesh.get_attribute(attr).value),
                                          np.asarray(spec.attributes[attr].default), err_msg=f"{path}.{attr}")


_FLOOR_SCRIPT = textwrap.dedent("""
    import json, sys
    from pxr import Sdf, Usd
    pairs, mains = json.loads(sys.argv[1])
    same = {ours: Sdf.Layer.FindOrOpen(ours).ExportToString() == Sdf.Layer.FindOrOpen(theirs).ExportToString()
            for ours, theirs in pairs}
    counts = {}
    for main in mains:
        stage = Usd.Stage.Open(main)
        prims = list(stage.TraverseAll())
        counts[main] = [sum(p.GetTypeName() == t for p in prims) for t in ("Mesh", "PhysicsFixedJoint")]
    print(json.dumps([".".join(map(str, Usd.GetVersion())), same, counts]))
""")


def test_the_declared_usd_core_floor_reads_them(outputs):
    """The floor usd-core opens every layer with the text it gives OpenUSD's copy of it, and
    composes each output with its joints and shards (the Meshes and joints today's usd-core finds)."""
    python = os.environ.get("USDFRACTURE_FLOOR_PYTHON")
    if not python and os.environ.get("CI"):
        pytest.fail("CI names no floor Python in USDFRACTURE_FLOOR_PYTHON (.ci/run makes one)")
    if not python:
        pytest.skip("USDFRACTURE_FLOOR_PYTHON names no Python with the floor usd-core (see the module's docstring)")
    from pxr import Usd

    pairs = [(str(a), str(b)) for layers in outputs.values() for a, b in layers]
    mains = [str(layers[0][0]) for layers in outputs.values()]
    run = subprocess.run([python, "-c", _FLOOR_SCRIPT, json.dumps([pairs, mains])], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    version, same, counts = json.loads(run.stdout.strip().splitlines()[-1])
    assert version == _declared_floor(), version
    assert all(same.values()) and len(same) == len(pairs), [p for p, ok in same.items() if not ok]
    for main in mains:
        stage = Usd.Stage.Open(main)
        prims = list(stage.TraverseAll())
        assert counts[main] == [sum(p.GetTypeName() == t for p in prims) for t in ("Mesh", "PhysicsFixedJoint")]
        assert counts[main][0] > 0, main


def _declared_floor() -> str:
    """usd-core's floor in pyproject.toml's dependencies, as usd-core gives its version ("0.25.5")."""
    import re
    from pathlib import Path

    text = (Path(__file__).parent.parent / "pyproject.toml").read_text()
    major, minor = re.search(r'"usd-core>=(\d+)\.(\d+)"', text).groups()
    return f"0.{major}.{minor}"
