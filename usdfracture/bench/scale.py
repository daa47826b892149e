"""Simulation cost against size: seconds of compute per simulated second of a built cube standing on
the ground, from 50 to 10 000 shards, loose (fixed joints ignored) and glued with each glue model,
on each engine installed (``scale.csv``, ``scale.png``). The physics engines run single-threaded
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
                if glue in stopped:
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
    return rows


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
    ax.set_ylabel(f"compute per simulated second [s] ({HZ:g} Hz, {ITERATIONS} iterations)")
    save(fig, ax, path, legend_size=7)
