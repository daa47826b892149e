"""``batch``: many assets in one run, nothing lost, nothing redone, the same bytes on any pool; and
fracture variants (several seeds in one stage)."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import trimesh
from sources import cube_stage, prim_stage
from usdcheck import assert_stage_ok

import usdfracture as uf
from usdfracture.batch import recorded_build


def library(root):
    """A folder of sources as a user has them: USD stages, mesh files in a sub-folder, and one
    file that is not a solid."""
    os.makedirs(root / "rocks", exist_ok=True)
    cube_stage(root / "cube.usda")
    prim_stage(root / "ball.usda", "Sphere")
    trimesh.creation.box((1.0, 0.6, 0.4)).export(root / "rocks" / "slab.stl")
    trimesh.creation.icosphere(2).export(root / "rocks" / "pebble.obj")
    (root / "rocks" / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 2\n")
    return root


def outputs(folder):
    """{relative path: bytes} of every file a batch wrote (the results table aside)."""
    found = {}
    for here, _, files in os.walk(folder):
        for f in files:
            if not f.startswith("batch-results"):
                path = os.path.join(here, f)
                found[os.path.relpath(path, folder)] = open(path, "rb").read()
    return found


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "usdfracture", *args], capture_output=True, text=True)


def test_a_library_with_one_broken_file(tmp_path):
    src, out = library(tmp_path / "lib"), tmp_path / "out"
    res = run_cli("batch", str(src), "-o", str(out), "-n", "8", "--workers", "2")
    assert res.returncode == 1, res.stderr  # one asset failed
    assert "failed rocks/broken.obj" in res.stderr and "4 built, 0 up to date, 1 failed" in res.stdout
    rows = {r["asset"]: r for r in csv.DictReader(open(out / "batch-results.csv"))}
    assert set(rows) == {"ball.usda", "cube.usda", "rocks/broken.obj", "rocks/pebble.obj", "rocks/slab.stl"}
    assert rows["rocks/broken.obj"]["status"] == "failed" and "rocks/broken.obj" in rows["rocks/broken.obj"]["error"]
    assert json.load(open(out / "batch-results.json"))[0]["asset"] == "ball.usda"  # input order
    for name in ("ball", "cube", "rocks/pebble", "rocks/slab"):
        path = out / f"{name}.fractured.usdc"
        assert rows[f"{name}.{'usda' if '/' not in name else ('obj' if 'pebble' in name else 'stl')}"]["shards"] == "8"
        assert_stage_ok(str(path), 8)
    assert not (out / "rocks" / "broken.fractured.usdc").exists()

    before = {p: os.stat(out / p).st_mtime_ns for p in outputs(out)}
    again = uf.batch([str(src)], str(out), 8, workers=2)
    assert (again["built"], again["skipped"], again["failed"]) == (0, 4, 1)  # only the broken one is tried again
    assert {p: os.stat(out / p).st_mtime_ns for p in outputs(out)} == before
    assert {r["asset"]: r["shards"] for r in again["results"] if r["status"] == "skipped"}["cube.usda"] == 8


def test_a_changed_option_or_source_rebuilds_only_that_asset(tmp_path):
    lib = tmp_path / "lib"
    os.makedirs(lib)
    cube_stage(lib / "a.usda")
    cube_stage(lib / "b.usda")
    trimesh.creation.box().export(lib / "c.stl")
    manifest = lib / "assets.csv"
    manifest.write_text("source,n,seed\na.usda,6,1\nb.usda,7,\nc.stl,5,3\n")
    out = tmp_path / "out"
    first = uf.batch([str(manifest)], str(out), workers=2)
    assert first["built"] == 3 and [r["shards"] for r in first["results"]] == [6, 7, 5]
    assert recorded_build(first["results"][0]["out"])["seed"] == 1

    manifest.write_text("source,n,seed\na.usda,6,2\nb.usda,7,\nc.stl,5,3\n")  # a new seed for a
    cube_stage(lib / "b.usda", size=2.0)  # new content for b (same name, same options)
    second = uf.batch([str(manifest)], str(out), workers=2)
    assert [r["status"] for r in second["results"]] == ["built", "built", "skipped"]
    assert recorded_build(second["results"][0]["out"])["seed"] == 2
    forced = uf.batch([str(manifest)], str(out), workers=1, force=True)
    assert forced["built"] == 3


@pytest.mark.parametrize("manifest, message", [
    ("source,n,colour\na.usda,5,red\n", "unknown column.*colour"),
    ("source,n\na.usda,five\n", "n must be int"),
    ("source,n\nmissing.usda,5\n", "missing.usda does not exist"),
    ("source,n\na.usda,0\n", "row 1: -n must be at least 1"),
    ("n\n5\n", "needs a 'source'"),
])
def test_bad_batch_input_is_refused_before_any_build(tmp_path, manifest, message):
    cube_stage(tmp_path / "a.usda")
    (tmp_path / "m.csv").write_text(manifest)
    with pytest.raises(uf.InputError, match=message):
        uf.batch([str(tmp_path / "m.csv")], str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()
    res = run_cli("batch", str(tmp_path / "m.csv"), "-o", str(tmp_path / "out"))
    assert res.returncode == 2 and res.stderr.count("\n") == 1


@pytest.mark.parametrize("name, text", [("m.csv", "source,n,seed\na.usda,5,2\n"),
                                        ("m.json", '[{"source": "a.usda", "n": 5, "seed": 2}]')])
def test_a_manifest_with_a_byte_order_mark_reads_as_without(tmp_path, name, text):
    """Spreadsheets save "CSV UTF-8" with a byte-order mark before the first column's name."""
    from usdfracture.batch import find_assets

    cube_stage(tmp_path / "a.usda")
    (tmp_path / name).write_bytes(b"\xef\xbb\xbf" + text.encode())
    (asset,) = find_assets([str(tmp_path / name)], str(tmp_path / "out"), 50, {})
    assert asset.src == str(tmp_path / "a.usda") and asset.n == 5 and asset.options["seed"] == 2


@pytest.mark.parametrize("arc", ["references", "payload", "subLayers", "variant"])
def test_a_change_in_a_layer_the_source_composes_rebuilds_it(tmp_path, arc):
    """The recorded digest covers every layer the composed source reads: the cube a source
    references (pays load, sublayers, or references in a variant) grows from 2 to 4, and the next
    batch rebuilds it to 64 m^3 instead of keeping the 8 m^3 output."""
    from pxr import Sdf

    from usdfracture.usd.info import stage_info

    lib = tmp_path / "lib"
    os.makedirs(lib / "parts")
    cube_stage(lib / "parts" / "cube.usda", size=2.0)
    src = Sdf.Layer.CreateNew(str(lib / "prop.usda"))
    src.defaultPrim = "World"
    if arc == "subLayers":
        src.subLayerPaths.append("./parts/cube.usda")
    else:
        world = Sdf.PrimSpec(src, "World", Sdf.SpecifierDef, "Xform")
        rock = Sdf.PrimSpec(world, "Rock", Sdf.SpecifierDef)
        ref = Sdf.Reference("./parts/cube.usda", "/World/Cube")
        if arc == "payload":
            rock.payloadList.Prepend(Sdf.Payload("./parts/cube.usda", "/World/Cube"))
        elif arc == "variant":
            vset = Sdf.VariantSetSpec(rock, "look")
            Sdf.VariantSpec(vset, "stone").primSpec.referenceList.Prepend(ref)
            rock.variantSelections["look"] = "stone"
            rock.variantSetNameList.Prepend("look")
        else:
            rock.referenceList.Prepend(ref)
    src.Save()
    out = tmp_path / "out"
    first = uf.batch([str(lib / "prop.usda")], str(out), 4, workers=1)
    assert first["built"] == 1, first["results"]
    assert uf.batch([str(lib / "prop.usda")], str(out), 4, workers=1)["skipped"] == 1
    cube_stage(lib / "parts" / "cube.usda", size=4.0)
    again = uf.batch([str(lib / "prop.usda")], str(out), 4, workers=1)
    assert again["built"] == 1
    (summary,) = [v for k, v in stage_info(again["results"][0]["out"]).items() if k.endswith("_fractured")]
    assert summary["volume"] == pytest.approx(64.0, rel=1e-9)


def test_two_assets_with_one_output_and_missing_inputs_are_refused(tmp_path):
    cube_stage(tmp_path / "a.usda")
    trimesh.creation.box().export(tmp_path / "a.stl")
    with pytest.raises(uf.InputError, match="would both be written"):
        uf.batch([str(tmp_path / "a.usda"), str(tmp_path / "a.stl")], str(tmp_path / "out"))
    with pytest.raises(uf.InputError, match="no such file"):
        uf.batch([str(tmp_path / "nope")], str(tmp_path / "out"))
    with pytest.raises(uf.InputError, match="-n must be at least 1"):
        uf.batch([str(tmp_path / "a.usda")], str(tmp_path / "out"), 0)


def test_killed_mid_batch_leaves_no_partial_output_and_resumes(tmp_path):
    lib = tmp_path / "lib"
    os.makedirs(lib)
    for k in range(8):
        cube_stage(lib / f"cube{k}.usda")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "usdfracture", "batch", str(lib), "-o", str(out), "-n", "150",
                             "--workers", "2", "-q"], start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and not list(out.glob("*.fractured.usdc")) and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the batch and its workers, mid-way
    proc.wait()
    finished = sorted(p.name for p in out.glob("*.fractured.usdc"))
    assert 0 < len(finished) < 8, "the kill came too late to test anything"
    for name in finished:  # what is there under an output's name is whole
        assert recorded_build(str(out / name)) is not None
    resumed = uf.batch([str(lib)], str(out), 150, workers=2)
    assert resumed["failed"] == 0 and resumed["skipped"] == len(finished) and resumed["built"] == 8 - len(finished)
    assert not [p for p in os.listdir(out) if p.startswith(".usdfracture-")]  # the killed saves' leftovers
    for k in range(8):
        assert recorded_build(str(out / f"cube{k}.fractured.usdc"))["n"] == 150


def _children(pid):
    """Pids of the live processes whose parent is ``pid`` (Linux /proc)."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = open(f"/proc/{entry}/stat").read()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid and stat.rsplit(")", 1)[1].split()[0] != "Z":
                found.append(int(entry))
    return found


def _alive(pid):
    try:
        state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_die_with_their_batch_and_leave_nothing(tmp_path, sig):
    """The batch alone is signalled mid-way (not its process group): its workers stop within a
    second or two, remove their staging folders, and write no output after it is gone."""
    lib = tmp_path / "lib"
    os.makedirs(lib)
    for k in range(12):  # about 20 s of work on 2 quiet cores: far more than the 1.5 s before the signal
        cube_stage(lib / f"cube{k}.usda")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "usdfracture", "batch", str(lib), "-o", str(out), "-n", "2000",
                             "--workers", "2", "-q"], start_new_session=True)
    deadline = time.time() + 120
    workers = []
    while time.time() < deadline and proc.poll() is None and len(workers) < 2:
        workers = _children(proc.pid)
        time.sleep(0.02)
    time.sleep(1.5)  # the workers are building
    assert proc.poll() is None and len(workers) == 2, "the batch finished before the signal"
    proc.send_signal(sig)

    def outputs_now():
        return sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) if out.exists() else []

    written = outputs_now()
    proc.wait(30)
    stop = time.time() + 3
    while time.time() < stop and any(_alive(w) for w in workers):
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "workers outlived their batch"
    time.sleep(1.0)
    assert outputs_now() == written  # nothing written after the signal
    assert not [p for p in os.listdir(out) if p.startswith(".usdfracture-")] if out.exists() else True
    for name in written:
        if name.endswith(".fractured.usdc"):
            assert recorded_build(str(out / name)) is not None


def test_the_same_bytes_from_any_number_of_workers_and_from_dask(tmp_path):
    src = library(tmp_path / "lib")
    os.remove(src / "rocks" / "broken.obj")
    one = uf.batch([str(src)], str(tmp_path / "one"), 10, workers=1, seed=4)
    two = uf.batch([str(src)], str(tmp_path / "two"), 10, workers=2, seed=4)
    assert one["built"] == two["built"] == 4
    assert outputs(tmp_path / "one") == outputs(tmp_path / "two")

    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask = uf.batch([str(src)], str(tmp_path / "dask"), 10, scheduler=cluster.scheduler_address, seed=4)
    assert dask["built"] == 4 and dask["failed"] == 0
    assert outputs(tmp_path / "dask") == outputs(tmp_path / "one")


def _select(tmp_path, out, root, pattern):
    """A layer over ``out`` that selects one fracture pattern, as a user's scene would."""
    from pxr import Sdf, Usd, UsdGeom, UsdPhysics

    asset = Usd.Stage.Open(out)
    layer = Sdf.Layer.CreateNew(str(tmp_path / f"select-{pattern}.usda"))
    layer.subLayerPaths.append(os.path.relpath(out, tmp_path))
    layer.defaultPrim = asset.GetDefaultPrim().GetName()
    stage = Usd.Stage.Open(layer)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.GetStageUpAxis(asset))
    UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.GetStageMetersPerUnit(asset))
    UsdPhysics.SetStageKilogramsPerUnit(stage, UsdPhysics.GetStageKilogramsPerUnit(asset))
    stage.OverridePrim(root).GetVariantSets().GetVariantSet("pattern").SetVariantSelection(pattern)
    layer.Save()
    return stage


def test_variants_switch_patterns_and_each_passes_the_contract(tmp_path):
    import numpy as np
    from pxr import Usd, UsdGeom

    src = cube_stage(tmp_path / "cube.usda")
    summary = uf.build(str(src), 9, seed=5, variants=3, out=str(tmp_path / "v.usdc"))
    assert [p["name"] for p in summary["patterns"]] == ["seed5", "seed6", "seed7"]
    points = []
    for pattern in ("seed5", "seed6", "seed7"):
        stage = _select(tmp_path, summary["out"], summary["root"], pattern)
        assert_stage_ok(stage.GetRootLayer().realPath, 9)
        shard = stage.GetPrimAtPath(summary["root"] + "/Shard_0000")
        points.append(np.asarray(UsdGeom.Mesh(shard).GetPointsAttr().Get()))
        single = uf.build(str(src), 9, seed=int(pattern[4:]), out=str(tmp_path / f"{pattern}.usdc"))
        alone_stage = Usd.Stage.Open(single["out"])  # kept: a prim expires with its stage
        alone = alone_stage.GetPrimAtPath(single["root"] + "/Shard_0000")
        assert np.array_equal(points[-1], np.asarray(UsdGeom.Mesh(alone).GetPointsAttr().Get()))
    assert not np.array_equal(points[0], points[1]) and not np.array_equal(points[1], points[2])
    stage = Usd.Stage.Open(summary["out"])  # the intact/fractured switch still works
    world = stage.GetPrimAtPath("/World")
    world.GetVariantSets().GetVariantSet("fracture").SetVariantSelection("intact")
    shard = stage.GetPrimAtPath(summary["root"] + "/Shard_0000")
    assert not (shard and shard.IsActive())
    with pytest.raises(uf.InputError, match="--variants needs seeded sites"):
        uf.build(str(src), sites=[[0.1, 0.1, 0.1], [-0.1, 0, 0]], variants=2, out=str(tmp_path / "x.usdc"))
