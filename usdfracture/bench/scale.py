"""Simulation cost against size: seconds of compute per simulated second of a built cube standing on
the ground, from 50 to 10 000 shards, loose (fixed joints ignored) and glued with each glue model,
on each engine installed (``scale.csv``, ``scale.png``); and what ``verify`` takes and says on the
stability cases, loose and glued (``scale_verify.csv``). The physics engines run single-threaded
here; the numbers are wall time per step times the rate."""
from __future__ import annotations

import os
import statistics
import tempfile
import time

#: the glue models measured, their label and line style
MODELS = (("none", "loose (no glue)", "o-"), ("cluster", "glued, cluster model", "s-"),
          ("joints", "glued, fixed joints", "^-"))
HZ = 240.0
ITERATIONS = 100  #: simulate's default
STEPS = 12  #: steps timed per case, after WARMUP (the pile starts to settle at once)
WARMUP = 2
#: a series stops once one of its steps takes this long (s): the next size would take minutes
SLOWEST_STEP = 10.0
#: the largest asset each glue model is loaded for: 10 000 shards as fixed joints (57 000 PyBullet
#: constraints) take too long to load (docs/benchmarks.md, Scale)
LARGEST = {"joints": 3000}


def step_cost(path: str, glue: str, *, steps: int = STEPS, repeat: int = 1) -> dict:
    """Load ``path`` with the glue model ``glue``, stand it on a ground plane (PyBullet, ``HZ``,
    ``ITERATIONS``) and time ``steps`` steps after ``WARMUP``: load seconds, median seconds per
    step and seconds per simulated second."""
    import warnings

    from ..bullet import LoaderWarning, load
    from ..bullet.simulate import Settings, add_ground, configure

    settings = Settings(hz=HZ, iterations=ITERATIONS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LoaderWarning)
        t0 = time.perf_counter()
        scene = load(path, glue_model=glue)
        loaded = time.perf_counter() - t0
    with scene:
        configure(scene, settings)
        add_ground(scene)
        for _ in range(WARMUP):
            scene.step()
        per_step = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            for _ in range(steps):
                scene.step()
            per_step.append((time.perf_counter() - t0) / steps)
    step = statistics.median(per_step)
    return dict(load_s=loaded, step_ms=1000 * step, compute_s_per_sim_s=step * HZ)


#: (shards, glued) of the verify cases: the stability bench's sizes, and 1 000 loose (quick: the first two)
VERIFY_CASES = ((50, False), (50, True), (200, False), (1000, True), (1000, False))


def verify_case(path: str) -> dict:
    """seconds, verdict and the iterations that stood (or were tried last) of ``verify(path)``."""
    from ..bullet.verify import verify

    t0 = time.perf_counter()
    report = verify(path)
    seconds = time.perf_counter() - t0
    standing = next(c for c in report["checks"] if c["name"] == "standing drift m")
    iterations = int(standing["note"].split(",")[1].split()[0])
    failed = [c["name"] for c in report["checks"] if not c["ok"]]
    return dict(verify_s=seconds, ok=report["ok"], iterations=iterations, failed=";".join(failed))


def run_verify_cases(out_dir: str, *, quick: bool = False, echo=print, progress=None) -> list[dict]:
    from .. import build
    from .report import concrete_cube, write_csv

    cases = VERIFY_CASES[:2] if quick else VERIFY_CASES
    say = progress or (lambda done, total, what=None: None)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        example = concrete_cube(tmp)
        for k, (n, glued) in enumerate(cases):
            kind = "glued" if glued else "loose"
            say(k, len(cases), f"verify {n} {kind} shards")
            path = os.path.join(tmp, f"{kind}{n}.usdc")
            build(example, n, out=path, seed=0, glue=glued)
            rows.append(dict(shards=n, glue="cluster" if glued else "none", **verify_case(path)))
            r = rows[-1]
            echo(f"verify {n:5d} {kind} shards: {'PASS' if r['ok'] else 'FAIL'} in {r['verify_s']:.1f} s, "
                 f"standing at {r['iterations']} iterations{'; failed: ' + r['failed'] if r['failed'] else ''}")
    write_csv(os.path.join(out_dir, "scale_verify.csv"), rows)
    return rows


def run_scale_bench(out_dir: str, *, quick: bool = False, repeat: int = 1, echo=print, progress=None) -> list[dict]:
    from .. import build
    from .report import concrete_cube, write_csv

    sizes = [50, 200] if quick else [50, 200, 1000, 3000, 10000]
    say = progress or (lambda done, total, what=None: None)
    rows, stopped = [], set()
    with tempfile.TemporaryDirectory() as tmp:
        example = concrete_cube(tmp)
        for k, n in enumerate(sizes):
            path = os.path.join(tmp, f"c{n}.usdc")
            say(k, len(sizes), f"building {n} shards")
            build(example, n, out=path, seed=0)  # glued; loaded loose it is the same bodies without joints
            for glue, label, _ in MODELS:
                if glue in stopped or n > LARGEST.get(glue, n):
                    continue
                say(k, len(sizes), f"{n} shards, {label}")
                row = dict(engine="pybullet", shards=n, glue=glue, hz=HZ, iterations=ITERATIONS,
                           **step_cost(path, glue, repeat=repeat))
                rows.append(row)
                echo(f"pybullet {n:6d} shards {label:22s}: {row['step_ms']:9.1f} ms a step, "
                     f"{row['compute_s_per_sim_s']:8.1f} s per simulated s (load {row['load_s']:.1f} s)")
                if row["step_ms"] / 1000 > SLOWEST_STEP:
                    stopped.add(glue)
                    echo(f"   ({label}: larger sizes not run, a step takes over {SLOWEST_STEP:g} s)")
        say(len(sizes), len(sizes), "done")
    write_csv(os.path.join(out_dir, "scale.csv"), rows)
    _chart(os.path.join(out_dir, "scale.png"), rows)
    return rows + run_verify_cases(out_dir, quick=quick, echo=echo, progress=progress)


def _chart(path: str, rows: list[dict]) -> None:
    from .report import figure, save

    fig, ax = figure(6.4)
    for engine in sorted({r["engine"] for r in rows}):
        for glue, label, style in MODELS:
            sel = sorted((r for r in rows if r["engine"] == engine and r["glue"] == glue), key=lambda r: r["shards"])
            if sel:
                ax.loglog([r["shards"] for r in sel], [r["compute_s_per_sim_s"] for r in sel], style,
                          label=f"{engine}: {label}")
    ax.axhline(1.0, color="k", ls=":", lw=0.8, label="real time")
    ax.set_xlabel("shards")
    ax.set_ylabel("compute per simulated second [s]")
    ax.set_title(f"a cube standing on the ground, PyBullet at {HZ:g} Hz, {ITERATIONS} iterations", fontsize=8)
    save(fig, ax, path, legend_size=7)
