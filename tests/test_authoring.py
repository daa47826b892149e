"""How stages are written: indexed primvars, the joints' text layer, the asset conventions that
pipelines' validators hold stages to."""
from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usdfracture.geometry.dedup import indexed


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 6), st.integers(1, 3), st.integers(0, 400), st.integers(0, 2**31 - 1))
def test_indexed_values_rebuild_every_row_and_hold_each_once(n_owners, width, n_rows, seed):
    rng = np.random.default_rng(seed)
    pool = rng.normal(size=(5, width)).astype(np.float32)  # few distinct rows: many repeats
    values = pool[rng.integers(0, 5, n_rows)]
    owner = np.sort(rng.integers(0, n_owners, n_rows))
    for hash_rows in (None, lambda bits, own: np.zeros(len(own), np.uint64)):  # the second: all collide
        kw = {} if hash_rows is None else {"hash_rows": hash_rows}
        distinct, start, local = indexed(values, owner, n_owners, **kw)
        assert start[0] == 0 and start[-1] == len(distinct) and np.all(np.diff(start) >= 0)
        assert np.array_equal(distinct[start[owner] + local], values)  # every row rebuilt exactly
        assert np.all(local < (start[owner + 1] - start[owner]))  # indices stay in their owner's values
        if hash_rows is not None:
            continue  # colliding hashes may store a value twice, never rebuild a row wrong
        for k in range(n_owners):
            own = distinct[start[k] : start[k + 1]]
            assert len(np.unique(own, axis=0)) == len(own)  # each distinct row once
            assert len(own) == len(np.unique(values[owner == k], axis=0))


def test_usd_sources_build_without_importing_trimesh(tmp_path):
    """trimesh is for mesh files and repairs: its import alone costs more than a 1 000-shard build."""
    import subprocess
    import sys

    from sources import prim_stage

    src = prim_stage(tmp_path / "ball.usda", "Sphere", radius=0.5)
    code = ("import sys, usdfracture as uf; uf.build(sys.argv[1], 20, out=sys.argv[2]); "
            "print('trimesh' in sys.modules)")
    res = subprocess.run([sys.executable, "-c", code, str(src), str(tmp_path / "o.usdc")], capture_output=True,
                         text=True, check=True)
    assert res.stdout.strip() == "False"


def _shard_arrays(path):
    """{shard name: (points, indices, mass)} of a written stage, as composed."""
    from pxr import Usd, UsdGeom, UsdPhysics

    stage = Usd.Stage.Open(str(path))
    out = {}
    for prim in stage.Traverse():
        if prim.GetTypeName() == "Mesh" and prim.GetName().startswith("Shard_"):
            mesh = UsdGeom.Mesh(prim)
            out[prim.GetName()] = (np.asarray(mesh.GetPointsAttr().Get()), np.asarray(mesh.GetFaceVertexIndicesAttr().Get()),
                                   UsdPhysics.MassAPI(prim).GetMassAttr().Get())
    return out


def test_many_shards_go_to_layers_written_by_workers(tmp_path, monkeypatch):
    """Planar shards go to crate layers of their own: one written in the process, and past
    ``SHARDS_PER_LAYER`` several, by worker processes; the composed stage holds the same shards
    either way, and runs give the same bytes."""
    import usdfracture as uf
    import usdfracture.usd.author as author
    from sources import cube_stage
    from usdcheck import assert_stage_ok

    src = cube_stage(tmp_path / "cube.usda")
    one = uf.build(str(src), 100, seed=3, out=str(tmp_path / "one.usdc"))
    monkeypatch.setattr(author, "SHARDS_PER_LAYER", 40)
    runs = []
    for k in range(2):
        (tmp_path / f"run{k}").mkdir()
        runs.append(uf.build(str(src), 100, seed=3, out=str(tmp_path / f"run{k}" / "o.usdc")))
    summary = runs[0]
    assert summary["shard_layers"] == ["o.usdc.shards-0001.usdc", "o.usdc.shards-0002.usdc", "o.usdc.shards-0003.usdc"]
    assert one["shard_layers"] == ["one.usdc.shards-0001.usdc"]
    assert_stage_ok(summary["out"], 100)
    a, b = _shard_arrays(one["out"]), _shard_arrays(summary["out"])
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name][0], b[name][0]) and np.array_equal(a[name][1], b[name][1])
        assert a[name][2] == b[name][2]
    for name in ["o.usdc", "o.usdc.bonds.usdc", *summary["shard_layers"]]:
        assert (tmp_path / "run0" / name).read_bytes() == (tmp_path / "run1" / name).read_bytes()
    uf.build(str(src), 50, seed=3, out=str(tmp_path / "run0" / "o.usdc"), glue=False)  # fewer layers, no bonds
    assert sorted(p.name for p in (tmp_path / "run0").iterdir()) == ["o.usdc", "o.usdc.shards-0001.usdc",
                                                                      "o.usdc.shards-0002.usdc"]
    flat = uf.build(str(src), 100, seed=3, out=str(tmp_path / "flat.usdc"), flatten=True)
    assert flat["shard_layers"] == [] and not list(tmp_path.glob("flat*.shards-*"))
    assert_stage_ok(flat["out"], 100)


def test_workers_need_no_main_guard_and_report_errors(tmp_path):
    """A plain script (no ``if __name__ == "__main__"``) can build a fracture written by workers,
    and a worker's failure comes back as an error with its traceback."""
    import subprocess
    import sys

    from sources import cube_stage
    from usdfracture.usd.workers import WorkerError, WorkerPool

    src = cube_stage(tmp_path / "cube.usda")
    script = tmp_path / "plain.py"
    script.write_text("import usdfracture as uf, usdfracture.usd.author as a\n"
                      "a.SHARDS_PER_LAYER = 10\n"
                      f"print(uf.build({str(src)!r}, 30, out={str(tmp_path / 'o.usdc')!r})['shard_layers'])\n")
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "o.usdc.shards-0003.usdc" in res.stdout
    import math
    import operator

    with WorkerPool(1) as pool:
        assert pool.submit(math.hypot, 3.0, 4.0).result() == 5.0
        with pytest.raises(WorkerError, match="ZeroDivisionError"):
            pool.submit(operator.truediv, 1, 0).result()
        with pytest.raises(ValueError, match="top-level functions"):
            pool.submit(lambda: 1)


def test_a_rebuild_removes_the_layers_it_no_longer_writes(tmp_path):
    """A loose rebuild removes the joints layer, also the text one of earlier versions (.bonds.usda)."""
    import usdfracture as uf
    from sources import cube_stage

    src = cube_stage(tmp_path / "cube.usda")
    out = tmp_path / "o.usdc"
    uf.build(str(src), 12, seed=1, out=str(out))
    assert (tmp_path / "o.usdc.bonds.usdc").exists()
    (tmp_path / "o.bonds.usda").write_text("#usda 1.0\n")  # what a build before the crate joints left
    uf.build(str(src), 12, seed=1, out=str(out), glue=False)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("o.")) == ["o.usdc", "o.usdc.shards-0001.usdc"]


def _composed(path):
    """(rigid bodies, joints) the stage at ``path`` composes."""
    from pxr import Usd, UsdPhysics

    stage = Usd.Stage.Open(str(path))
    prims = list(stage.Traverse())
    return (sum(p.HasAPI(UsdPhysics.RigidBodyAPI) for p in prims), sum(p.IsA(UsdPhysics.FixedJoint) for p in prims))


def test_outputs_of_one_stem_keep_their_own_layers(tmp_path):
    """v.usdc, v.usda and a flattened v.usd side by side: no build changes what another composes,
    and no name of one output's layers can be given as an output."""
    import usdfracture as uf
    from sources import cube_stage

    src = str(cube_stage(tmp_path / "cube.usda"))
    a = uf.build(src, 10, out=str(tmp_path / "v.usdc"))
    b = uf.build(src, 50, seed=7, out=str(tmp_path / "v.usda"))
    assert a["bonds_layer"] == "v.usdc.bonds.usdc" and b["shard_layers"] == ["v.usda.shards-0001.usdc"]
    assert _composed(tmp_path / "v.usdc") == (10, a["bonds"]) and _composed(tmp_path / "v.usda") == (50, b["bonds"])
    uf.build(src, 20, out=str(tmp_path / "v.usd"), flatten=True)
    uf.build(src, 30, seed=2, out=str(tmp_path / "v.usdc"), glue=False)  # a loose rebuild of one of them
    assert _composed(tmp_path / "v.usdc") == (30, 0) and _composed(tmp_path / "v.usda") == (50, b["bonds"])
    assert _composed(tmp_path / "v.usd")[0] == 20
    with pytest.raises(uf.InputError, match="a layer v.usda composes"):
        uf.build(src, 5, out=str(tmp_path / "v.usda.bonds.usdc"))
    assert _composed(tmp_path / "v.usda") == (50, b["bonds"])


def test_a_rebuild_keeps_layers_of_the_old_naming_another_output_composes(tmp_path):
    """Before the layers carried their output's extension, v.usdc and v.usda both sublayered
    v.bonds.usdc; rebuilding v.usdc keeps what v.usda still composes, and once nothing does, the
    next rebuild removes it."""
    from pxr import Sdf

    import usdfracture as uf
    from sources import cube_stage

    src = str(cube_stage(tmp_path / "cube.usda"))
    b = uf.build(src, 40, seed=7, out=str(tmp_path / "v.usda"))
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "v.usda"))  # rewritten as the old naming had it
    for name in ("bonds.usdc", "shards-0001.usdc"):
        os.rename(tmp_path / f"v.usda.{name}", tmp_path / f"v.{name}")
    layer.subLayerPaths = ["v.bonds.usdc", "v.shards-0001.usdc", "cube.usda"]
    layer.Save()
    assert _composed(tmp_path / "v.usda") == (40, b["bonds"])
    uf.build(src, 12, out=str(tmp_path / "v.usdc"))
    assert _composed(tmp_path / "v.usda") == (40, b["bonds"])
    os.remove(tmp_path / "v.usda")
    uf.build(src, 12, out=str(tmp_path / "v.usdc"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cube.usda", "v.usdc", "v.usdc.bonds.usdc",
                                                          "v.usdc.shards-0001.usdc"]
