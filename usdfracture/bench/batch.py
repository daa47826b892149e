"""Many assets: assets per minute of ``usdfracture batch`` with 1 and 2 local workers and through a
Dask ``LocalCluster`` of 2 worker processes, against a shell loop of ``usdfracture build`` (one
Python start-up per asset); the per-asset cost, the bytes written and moved, and a rerun that
finds everything current."""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

ASSETS, QUICK_ASSETS = 100, 12
SHARDS = 50
LOOP_ASSETS = 10  #: the shell loop is timed on this many assets and scaled (it is the slow way)
DASK_OVERHEAD_TARGET = 1.2  #: Dask LocalCluster against the local pool, same workers


def library(folder: str, count: int) -> list[str]:
    """``count`` source stages, boxes of varied proportions (so no two assets are the same work)."""
    from pxr import Gf, Usd, UsdGeom, UsdPhysics

    paths = []
    for k in range(count):
        path = os.path.join(folder, f"prop{k:03d}.usda")
        stage = Usd.Stage.CreateNew(path)
        UsdGeom.SetStageUpAxis(stage, "Z")
        UsdGeom.SetStageMetersPerUnit(stage, 1.0)
        UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
        world = UsdGeom.Xform.Define(stage, "/World")
        stage.SetDefaultPrim(world.GetPrim())
        cube = UsdGeom.Cube.Define(stage, "/World/Prop")
        cube.AddScaleOp().Set(Gf.Vec3f(1.0 + 0.02 * k, 1.0, 0.5 + 0.01 * (k % 50)))
        stage.Save()
        paths.append(path)
    return paths


def _folder_bytes(folder: str) -> int:
    return sum(os.path.getsize(os.path.join(here, f)) for here, _, files in os.walk(folder) for f in files
               if not f.startswith("batch-results"))


def _shell_loop(src: str, tmp: str, count: int, echo) -> dict:
    """The row of a shell loop of ``usdfracture build`` over the first ``LOOP_ASSETS`` sources in
    ``src`` (one Python start-up per asset), its seconds scaled to ``count`` assets."""
    loop_sources = sorted(os.listdir(src))[:LOOP_ASSETS]
    loop_out = os.path.join(tmp, "loop")
    os.makedirs(loop_out)
    t0 = time.perf_counter()
    for name in loop_sources:
        out = os.path.join(loop_out, name.replace(".usda", ".fractured.usdc"))
        subprocess.run([sys.executable, "-m", "usdfracture", "build", os.path.join(src, name), "-n", str(SHARDS),
                        "-q", "-o", out], check=True)
    loop = (time.perf_counter() - t0) / len(loop_sources)
    echo(f"  shell loop:  {60.0 / loop:6.1f} assets/min ({loop:.2f} s per asset, Python start-up included)")
    return dict(mode="shell loop of build", workers=1, assets=len(loop_sources), shards=SHARDS,
                seconds=loop * count, assets_per_minute=60.0 / loop, build_seconds_per_asset=loop)


def _compare(rows: list, built_rows: list, echo) -> None:
    """Each row's seconds against the local pool of 2 workers (``seconds_vs_local_2``), the bytes a
    scheduler moves per asset, and what 10 000 assets would take."""
    local2 = next(r for r in rows if r["mode"] == "local" and r["workers"] == 2)
    for r in rows:
        r["seconds_vs_local_2"] = r["seconds"] / local2["seconds"] * (local2["assets"] / r["assets"])
    dask = [r for r in rows if r["mode"] == "dask"]
    if dask:
        ratio = dask[0]["seconds_vs_local_2"]
        echo(f"  dask against the local pool (2 workers each): {ratio:.2f}x (target at most {DASK_OVERHEAD_TARGET}x)")
    import pickle

    sample = built_rows[0]
    task = dict(name=sample["asset"], src=os.path.join("lib", sample["asset"]), out=sample["out"], n=SHARDS,
                options={}, verify=False)
    moved = len(pickle.dumps(task)) + len(pickle.dumps(sample))
    for r in rows:
        r["scheduler_bytes_per_asset"] = moved
    echo(f"  moved through a scheduler per asset: {moved} bytes (the task's paths and options, its result row); "
         "the output is written by the worker itself")
    per_worker = local2["assets_per_minute"] / 2
    echo(f"  sizing: 10 000 assets of {SHARDS} shards at {per_worker:.0f} assets/min per worker: "
         f"{10000 / per_worker / 60:.1f} worker-hours ({10000 / per_worker / 60 / 32:.2f} h on 32 workers), "
         f"{local2['mb_per_asset'] * 10000 / 1e3:.1f} GB of output")


def run_batch_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    """Rows: mode, workers, assets, seconds (median of ``repeat`` runs, fresh output each), assets
    per minute, seconds per asset inside the builds, MB written per asset, ratio to the local pool."""
    from .. import batch
    from .report import write_csv

    count = QUICK_ASSETS if quick else ASSETS
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "lib")
        os.makedirs(src)
        library(src, count)

        built_rows = []

        def timed(label, workers, run):
            times, built = [], None
            for r in range(repeat):
                out = os.path.join(tmp, f"{label}-{workers}-{r}")
                t0 = time.perf_counter()
                built = run(out)
                times.append(time.perf_counter() - t0)
            seconds = statistics.median(times)
            inside = statistics.median(float(x["seconds"]) for x in built["results"])
            row = dict(mode=label, workers=workers, assets=count, shards=SHARDS, seconds=seconds,
                       assets_per_minute=60.0 * count / seconds, build_seconds_per_asset=inside,
                       mb_per_asset=_folder_bytes(out) / count / 1e6, failed=built["failed"])
            rows.append(row)
            built_rows[:] = built["results"]
            echo(f"  {label:<12} {workers} worker(s): {seconds:6.2f} s  {row['assets_per_minute']:6.1f} assets/min  "
                 f"(build {inside:.3f} s/asset, {row['mb_per_asset']:.2f} MB/asset)")
            return out

        timed("local", 1, lambda out: batch([src], out, SHARDS, workers=1))
        last = timed("local", 2, lambda out: batch([src], out, SHARDS, workers=2))
        t0 = time.perf_counter()
        rerun = batch([src], last, SHARDS, workers=2)
        rows.append(dict(mode="rerun (all current)", workers=2, assets=count, shards=SHARDS,
                         seconds=time.perf_counter() - t0, failed=rerun["failed"]))
        rows[-1]["assets_per_minute"] = 60.0 * count / rows[-1]["seconds"]
        echo(f"  rerun, all current: {rows[-1]['seconds']:.2f} s")
        try:
            import distributed
        except ModuleNotFoundError:
            echo("  dask: not installed (pip install 'usdfracture[dask]'), skipped")
        else:
            with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                          dashboard_address=None) as cluster:
                timed("dask", 2, lambda out: batch([src], out, SHARDS, scheduler=cluster.scheduler_address))
        rows.append(_shell_loop(src, tmp, count, echo))
    _compare(rows, built_rows, echo)
    write_csv(os.path.join(out_dir, "batch.csv"), rows)
    return rows
