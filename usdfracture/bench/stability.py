"""Where the simulation settings fail: rest drift against time step, substeps and solver iterations,
for a built cube as loose shards and as the glued cluster, with the compute each setting costs."""
from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from .report import figure, save, write_csv


def _standing(path: str, glue: str, hz: float, substeps: int, iterations: int, seconds: float):
    """(drift m, seconds of compute per simulated second, bonds broken) of the asset on a friction-1
    ground, its fixed joints simulated as ``glue`` ("none": loose shards)."""
    import warnings

    from ..bullet import LoaderWarning, load
    from ..bullet.materials import Material
    from ..bullet.simulate import Settings, add_ground, configure, run, set_friction

    settings = Settings(hz=hz, substeps=substeps, iterations=iterations)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LoaderWarning)
        scene = load(path, glue_model=glue)
    try:
        configure(scene, settings)
        add_ground(scene, material=Material(1.0, 1.0, 0.0))
        set_friction(scene, 1.0)
        p0 = scene.com_positions()
        t0 = time.perf_counter()
        run(scene, seconds, settings)
        cost = (time.perf_counter() - t0) / seconds
        drift = float(np.linalg.norm(scene.com_positions() - p0, axis=1).max())
        broken = len(scene.glue.broken_log) if scene.glue is not None else 0
        return drift if np.isfinite(drift) else float("inf"), cost, broken
    finally:
        scene.disconnect()


def run_stability_bench(out_dir: str, *, quick: bool = False, repeat: int = 1, echo=print) -> list[dict]:
    from .. import build

    from .report import concrete_cube

    if quick:
        configs = [(50, "none", hz, it, 1) for hz in (120, 240) for it in (25, 50, 100)]
        configs += [(50, "cluster", 240, it, 1) for it in (10, 25, 50)]
    else:
        configs = [(50, "none", hz, it, 1) for hz in (120, 240, 480) for it in (25, 50, 100, 200)]
        configs += [(50, "none", 240, it, 2) for it in (25, 50, 100)]  # substeps against iterations
        configs += [(200, "none", 240, it, 1) for it in (50, 100, 200)]
        configs += [(n, "cluster", hz, it, 1) for n in (50, 1000) for hz in (60, 240) for it in (10, 25, 50)]
    seconds = 1.0 if quick else 2.0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        example = concrete_cube(tmp)
        for n in sorted({c[0] for c in configs}):
            path = os.path.join(tmp, f"c{n}.usdc")
            build(example, n, out=path, seed=0)
            for _, glue, hz, it, sub in [c for c in configs if c[0] == n]:
                drift, cost, broken = _standing(path, glue, hz, sub, it, seconds)
                ok = drift <= 5e-3 and broken == 0
                rows.append(dict(shards=n, glue=glue, hz=hz, iterations=it, substeps=sub, seconds=seconds,
                                 drift_mm_per_m=drift * 1000.0, compute_s_per_sim_s=cost, bonds_broken=broken,
                                 passes=ok))
                echo(f"shards={n:4d} {'loose' if glue == 'none' else glue:7s} hz={hz:4d} iterations={it:4d} substeps={sub}: drift "
                     f"{drift * 1000:8.2f} mm/m in {seconds:g} s, {cost:6.2f} s per simulated s"
                     f"{'' if ok else '  (falls apart)' if broken == 0 else f'  ({broken} bonds broke)'}")
    write_csv(os.path.join(out_dir, "stability.csv"), rows)
    _chart(os.path.join(out_dir, "stability.png"), rows)
    return rows


def _chart(path: str, rows: list[dict]) -> None:
    fig, ax = figure(6.4)
    keys = sorted({(r["glue"], r["shards"], r["hz"], r["substeps"]) for r in rows})
    for glue, n, hz, sub in keys:
        sel = [r for r in rows if (r["glue"], r["shards"], r["hz"], r["substeps"]) == (glue, n, hz, sub)]
        sel.sort(key=lambda r: r["compute_s_per_sim_s"])
        ax.loglog([r["compute_s_per_sim_s"] for r in sel], [max(r["drift_mm_per_m"], 1e-3) for r in sel],
                  "o-" if glue == "none" else "s--",
                  label=f"{n} {'loose' if glue == 'none' else 'glued (cluster)'}, {hz} Hz, {sub} substep{'s' if sub > 1 else ''}")
        for r in sel:
            ax.annotate(str(r["iterations"]), (r["compute_s_per_sim_s"], max(r["drift_mm_per_m"], 1e-3)),
                        fontsize=6, xytext=(2, 2), textcoords="offset points")
    ax.axhline(5.0, color="k", ls="--", lw=0.8, label="verify limit: 5 mm per m")
    ax.set_xlabel("compute time per simulated second [s] (labels: solver iterations)")
    ax.set_ylabel("rest drift on the ground, friction 1 [mm per m]")
    save(fig, ax, path, legend_size=6)
