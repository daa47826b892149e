"""Where the simulation settings fail: rest drift, interpenetration and energy against time step,
substeps and solver iterations, for a built cube, with the step time each setting costs."""
from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from .report import figure, save, write_csv


def _standing(path: str, hz: float, substeps: int, iterations: int, seconds: float):
    """(drift m, seconds of compute per simulated second) of the asset on a friction-1 ground."""
    from ..bullet.simulate import Settings, add_ground, configure, run, set_friction
    from ..bullet.verify import _fresh

    settings = Settings(hz=hz, substeps=substeps, iterations=iterations)
    scene = _fresh(path, 0.001)
    try:
        configure(scene, settings)
        add_ground(scene, friction=1.0, restitution=0.0)
        set_friction(scene, 1.0)
        p0 = scene.com_positions()
        t0 = time.perf_counter()
        run(scene, seconds, settings)
        cost = (time.perf_counter() - t0) / seconds
        drift = float(np.linalg.norm(scene.com_positions() - p0, axis=1).max())
        return drift if np.isfinite(drift) else float("inf"), cost
    finally:
        scene.disconnect()


def run_stability_bench(out_dir: str, *, quick: bool = False, repeat: int = 1, echo=print) -> list[dict]:
    from .. import build

    example = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "cube.usda")
    if quick:
        configs = [(50, hz, it, 1) for hz in (120, 240) for it in (25, 50, 100)]
    else:
        configs = [(50, hz, it, sub) for hz in (120, 240, 480) for it in (25, 50, 100, 200) for sub in (1, 2)]
        configs += [(200, 240, it, 1) for it in (50, 100, 200, 400)]
    seconds = 1.0 if quick else 2.0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sorted({c[0] for c in configs}):
            path = os.path.join(tmp, f"c{n}.usdc")
            build(example, n, out=path, seed=0)
            for _, hz, it, sub in [c for c in configs if c[0] == n]:
                drift, cost = _standing(path, hz, sub, it, seconds)
                rows.append(dict(shards=n, hz=hz, iterations=it, substeps=sub, seconds=seconds,
                                 drift_mm_per_m=drift * 1000.0, compute_s_per_sim_s=cost, passes=drift <= 5e-3))
                echo(f"shards={n:4d} hz={hz:4d} iterations={it:4d} substeps={sub}: drift "
                     f"{drift * 1000:8.2f} mm/m in {seconds:g} s, {cost:6.2f} s per simulated s"
                     f"{'' if drift <= 5e-3 else '  (falls apart)'}")
    write_csv(os.path.join(out_dir, "stability.csv"), rows)
    _chart(os.path.join(out_dir, "stability.png"), rows)
    return rows


def _chart(path: str, rows: list[dict]) -> None:
    fig, ax = figure(6.4)
    keys = sorted({(r["shards"], r["hz"], r["substeps"]) for r in rows})
    for n, hz, sub in keys:
        sel = [r for r in rows if (r["shards"], r["hz"], r["substeps"]) == (n, hz, sub)]
        sel.sort(key=lambda r: r["compute_s_per_sim_s"])
        ax.loglog([r["compute_s_per_sim_s"] for r in sel], [max(r["drift_mm_per_m"], 1e-3) for r in sel], "o-",
                  label=f"{n} shards, {hz} Hz, {sub} substep{'s' if sub > 1 else ''}")
        for r in sel:
            ax.annotate(str(r["iterations"]), (r["compute_s_per_sim_s"], max(r["drift_mm_per_m"], 1e-3)),
                        fontsize=6, xytext=(2, 2), textcoords="offset points")
    ax.axhline(5.0, color="k", ls="--", lw=0.8, label="verify limit: 5 mm per m")
    ax.set_xlabel("compute time per simulated second [s] (labels: solver iterations)")
    ax.set_ylabel("rest drift on the ground, friction 1 [mm per m]")
    save(fig, ax, path, legend_size=6)
