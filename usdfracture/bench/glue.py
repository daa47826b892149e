"""Glue: time to find bonds, stage bytes per bond, and the step time of a glued asset resting on the
ground as fixed joints, as one cluster body with its bond stress solve (the default), and loose
(``glue.csv``, ``glue.png``)."""
from __future__ import annotations

import os
import statistics
import tempfile
import time



def run_glue_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    from ..mechanics.bonds import find_bonds
    from ..fracture import fracture
    from ..geometry.solids import Box
    from .report import write_csv

    rows = []
    for n in ([1000] if quick else [1000, 10000]):
        fr = fracture(Box(), n, seed=0)
        fr.volumes
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            bonds = find_bonds(fr)
            times.append(time.perf_counter() - t0)
        rows.append(dict(case="find bonds", shards=n, bonds=len(bonds), slivers=bonds.slivers,
                         seconds=statistics.median(times)))
        echo(f"find bonds, {n} shards: {len(bonds)} bonds ({bonds.slivers} sliver faces left unbonded) in "
             f"{rows[-1]['seconds']:.3f} s")
    rows += _bytes_per_bond(echo, quick)
    rows += _step_times(echo, quick)
    write_csv(os.path.join(out_dir, "glue.csv"), rows)
    _chart([r for r in rows if r["case"].startswith("step")], os.path.join(out_dir, "glue.png"))
    return rows


def _bytes_per_bond(echo, quick) -> list[dict]:
    from ..build import build

    rows = []
    from .report import concrete_cube

    with tempfile.TemporaryDirectory() as tmp:
        example = concrete_cube(tmp)
        for ext in (".usdc", ".usda"):
            n = 200 if quick else 1000
            glued = build(example, n, out=os.path.join(tmp, f"g{ext}"))
            build(example, n, out=os.path.join(tmp, f"l{ext}"), glue=False)
            extra = os.path.getsize(os.path.join(tmp, f"g{ext}")) - os.path.getsize(os.path.join(tmp, f"l{ext}"))
            rows.append(dict(case=f"stage bytes per bond ({ext})", shards=n, bonds=glued["bonds"],
                             bytes_per_bond=extra / glued["bonds"],
                             bytes_per_shard=os.path.getsize(os.path.join(tmp, f"l{ext}")) / n))
            echo(f"{ext}: {n} shards, {glued['bonds']} bonds: {extra / glued['bonds']:.0f} bytes per bond "
                 f"({rows[-1]['bytes_per_shard']:.0f} per shard without glue)")
    return rows


MODELS = (("joints", "step, fixed joints", "o-"), ("cluster", "step, cluster (one body + bond stress)", "s-"),
          ("none", "step, loose shards (no glue)", "^--"))


def _step_times(echo, quick) -> list[dict]:
    """Load time and median step time (100 steps at rest on the ground, 30 in quick runs; 50 solver
    iterations) of the glued asset as fixed joints, as one cluster body with the bond stress solve,
    and loose."""
    from ..build import build
    from ..bullet import load
    from ..bullet.simulate import Settings, add_ground, configure

    rows = []
    settings = Settings(iterations=50)
    from .report import concrete_cube

    with tempfile.TemporaryDirectory() as tmp:
        example = concrete_cube(tmp)
        for n in ([50, 200] if quick else [50, 200, 1000]):
            path = os.path.join(tmp, f"g{n}.usdc")
            summary = build(example, n, out=path)
            steps = {}
            for model, case, _ in MODELS:
                t0 = time.perf_counter()
                scene = load(path, glue_model=model)
                loaded = time.perf_counter() - t0
                configure(scene, settings)
                add_ground(scene)
                steps[model] = _median_step(scene.step, 30 if quick else 100)
                broken = len(scene.glue.broken_log) if scene.glue is not None else 0
                scene.disconnect()
                rows.append(dict(case=case, shards=n, bonds=summary["bonds"], step_ms=steps[model] * 1e3,
                                 load_s=loaded, broken_at_rest=broken))
            echo(f"{n} shards, {summary['bonds']} bonds: step {steps['joints'] * 1e3:.2f} ms as joints, "
                 f"{steps['cluster'] * 1e3:.2f} ms as a cluster ({steps['joints'] / steps['cluster']:.0f}x less), "
                 f"{steps['none'] * 1e3:.2f} ms loose")
    return rows


def _median_step(step, count: int) -> float:
    times = []
    for _ in range(count):
        t0 = time.perf_counter()
        step()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _chart(rows, path):
    from .report import figure, save

    fig, ax = figure()
    for _, case, marker in MODELS:
        r = [x for x in rows if x["case"] == case]
        ax.plot([x["bonds"] for x in r], [x["step_ms"] for x in r], marker, label=case)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("bonds (50, 200, 1000 shards of a 1 m cube)")
    ax.set_ylabel("step time at rest, 50 iterations (ms)")
    ax.set_title("What glue costs per step: joints, the cluster model, loose shards")
    save(fig, ax, path)
