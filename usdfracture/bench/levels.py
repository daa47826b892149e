"""Levels: 1 000 leaves in 20 chunks against the flat asset (``levels.csv``, ``levels.png``).

A concrete wall (4 x 0.3 x 2 m, 2400 kg/m^3, standing on z = 0) is built flat (strength 1 MPa), with
two levels at equal strengths (1 MPa, 1 MPa: the flat asset's bonds) and with weak mortar (0.2 MPa
between chunks, 1 MPa inside them). Each is loaded as an engine sees it: the flat asset, a levels
asset's ``chunks`` variant (chunk bodies and their joints, what a plain engine simulates) and its
``shards`` variant (the leaves, which the cluster model keeps as one body per intact piece). Rows:
bodies and joints as loaded; seconds per step at rest; a 100 kg ball at 10 m/s into the middle of
the -Y face, then 0.5 s: bonds broken (and of which level), pieces, seconds per step after the hit
and of the steps that split; the output's bytes (every layer). PhysX (``usdfracture[physx]``):
the flat asset and the chunks variant, its own fixed joints.
"""
from __future__ import annotations

import os
import statistics
import tempfile
import time

import numpy as np

HZ = 240.0
WALL = (4.0, 0.3, 2.0)
STRENGTHS = (("flat", None), ("levels, equal", (1e6, 1e6)), ("levels, mortar", (2e5, 1e6)))
BALL = dict(mass=100.0, radius=0.15, speed=10.0)


def run_levels_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    from .report import write_csv

    n, chunks = (200, 10) if quick else (1000, 20)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, strengths in STRENGTHS:
            path, built = _build(tmp, name, n, chunks, strengths)
            views = [None] if strengths is None else ["chunks", "shards"]
            for view in views:
                row = dict(asset=name, view=view or "flat", shards=n, chunks=0 if strengths is None else chunks,
                           build_s=built, bytes=_bytes(path), **_bullet(path, view))
                rows.append(row)
                echo(_line("PyBullet", row))
                if view != "shards":
                    physx = _physx(path)
                    if physx is not None:
                        rows.append({**row, **physx})
                        echo(_line("PhysX", rows[-1]))
    write_csv(os.path.join(out_dir, "levels.csv"), rows)
    _chart(rows, os.path.join(out_dir, "levels.png"))
    return rows


def _line(engine: str, row: dict) -> str:
    levels = f" (level 1: {row['broken_level1']}, 2: {row['broken_level2']})" if row.get("broken_level1") is not None \
        else ""
    return (f"{engine} {row['asset']}, {row['view']}: {row['bodies']} bodies, {row['joints']} joints; "
            f"{row['rest_step_ms']:.2f} ms a step at rest, {row['hit_step_ms']:.2f} after the hit; broken "
            f"{row['broken']}{levels}, {row['pieces']} pieces; {row['bytes'] / 1e6:.2f} MB")


def _build(folder: str, name: str, n: int, chunks: int, strengths) -> tuple:
    """(output path, build seconds) of the wall built flat or with two levels."""
    from ..build import build
    from .structures import box_stage

    src = os.path.join(folder, "wall.usda")
    if not os.path.exists(src):
        box_stage(src, WALL, (0.0, 0.0, WALL[2] / 2))
    out = os.path.join(folder, f"{name.replace(', ', '_')}.usdc")
    levels = {} if strengths is None else dict(levels=2, chunks=chunks, level_strength=strengths)
    t0 = time.perf_counter()
    build(src, n, out=out, seed=0, density=2400.0, strength=1e6, **levels)
    return out, time.perf_counter() - t0


def _bytes(path: str) -> int:
    """The bytes of an output and the layers beside it."""
    folder, name = os.path.split(path)
    return sum(os.path.getsize(os.path.join(folder, f)) for f in os.listdir(folder) if f.startswith(name))


def _bullet(path: str, view: str | None) -> dict:
    """The PyBullet (cluster model) figures of one view of the wall (see the module notes)."""
    import warnings

    from pxr import Usd

    from ..bullet import load
    from ..bullet.simulate import Settings, add_ground, configure, fire_projectile, lowest_point
    from ..usd.levelstage import selected_level

    stage = Usd.Stage.Open(path)
    level = np.asarray(stage.GetPrimAtPath("/World/Cube_fractured/Bonds").GetAttribute(
        "usdfracture:bonds:level").Get() or [], int) if view == "shards" else None
    with selected_level(stage, view or "shards"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scene = load(stage)
        with scene:
            settings = Settings(hz=HZ, iterations=50)
            configure(scene, settings)
            add_ground(scene, lowest_point(scene))
            bodies, joints = len(scene.dynamic), len(scene.glue.joints) if scene.glue else 0
            rest = _step_times(scene, int(0.25 * HZ))[0]
            lo = np.min([b.bounds[0] for b in scene.dynamic], axis=0)
            hi = np.max([b.bounds[1] for b in scene.dynamic], axis=0)
            centre = (lo + hi) / 2
            fire_projectile(scene, [centre[0], lo[1], centre[2]], [0.0, BALL["speed"], 0.0], mass=BALL["mass"],
                            radius=BALL["radius"])
            hit, split = _step_times(scene, int(0.5 * HZ))
            broken = [int(p.rsplit("_", 1)[1]) for _, p in scene.glue.broken_log] if scene.glue else []
            pieces = len(scene.glue.pieces()) if scene.glue else bodies
    out = dict(engine="pybullet", bodies=bodies, joints=joints, rest_step_ms=1e3 * statistics.median(rest),
               hit_step_ms=1e3 * statistics.median(hit), split_step_ms=1e3 * statistics.mean(split) if split else 0.0,
               broken=len(broken), pieces=pieces)
    if level is not None and len(level):
        out.update(broken_level1=int((level[broken] == 1).sum()), broken_level2=int((level[broken] == 2).sum()))
    return out


def _step_times(scene, steps: int) -> tuple:
    """(seconds of every step, seconds of the steps that broke bonds) over ``steps`` steps."""
    times, split = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        broke = scene.step()
        times.append(time.perf_counter() - t0)
        if broke:
            split.append(times[-1])
    return times, split


def _physx(path: str) -> dict | None:
    """PhysX's figures of the stage as selected (the flat asset, or the chunks variant), or None
    where PhysX is not installed."""
    try:
        import ovphysx  # noqa: F401
    except ImportError:
        return None
    from ..physx.scene import PhysxScene
    from ..physx.simulate import impact_setup

    probe = PhysxScene(path, hz=HZ)
    lo, hi = probe.bounds
    centre = (lo + hi) / 2
    projectile = dict(target=[float(centre[0]), float(lo[1]), float(centre[2])], velocity=[0.0, BALL["speed"], 0.0],
                      mass=BALL["mass"], radius=BALL["radius"])
    with PhysxScene(path, impact_setup(probe, probe.lowest, None, None, None, None), hz=HZ, stage=probe.stage) as run:
        bodies, joints = len(run.mass), run.joint_count()
        t0 = time.perf_counter()
        for _ in range(int(0.25 * HZ) // 4):
            run.step(4)
        rest = (time.perf_counter() - t0) / int(0.25 * HZ)
    with PhysxScene(path, impact_setup(probe, probe.lowest, projectile, None, None, None), hz=HZ,
                    stage=probe.stage) as run:
        t0 = time.perf_counter()
        for _ in range(int(0.5 * HZ) // 4):  # breaks are read every 4 steps, as the engines section does
            run.step(4)
        hit = (time.perf_counter() - t0) / int(0.5 * HZ)
        broken, pieces = run.broken(), run.pieces()
    return dict(engine="physx", bodies=bodies, joints=joints, rest_step_ms=1e3 * rest, hit_step_ms=1e3 * hit,
                split_step_ms=None, broken=broken, pieces=pieces, broken_level1=None, broken_level2=None)


def _chart(rows: list, path: str) -> None:
    """Seconds per step at rest and after the hit, and bodies, for each engine, asset and view."""
    from .report import figure, save

    fig, ax = figure(9.0, 3.8, ncols=2)
    labels = [f"{r['engine']}\n{r['asset']}\n{r['view']}" for r in rows]
    x = np.arange(len(rows))
    ax[0].bar(x - 0.2, [r["rest_step_ms"] for r in rows], 0.4, label="at rest")
    ax[0].bar(x + 0.2, [r["hit_step_ms"] for r in rows], 0.4, label="after the hit")
    ax[0].set_ylabel("ms per step (240 Hz)")
    ax[1].bar(x - 0.2, [r["bodies"] for r in rows], 0.4, label="bodies")
    ax[1].bar(x + 0.2, [r["joints"] for r in rows], 0.4, label="joints")
    ax[1].set_yscale("log")
    for a in ax:
        a.set_xticks(x)
        a.set_xticklabels(labels, fontsize=5)
    ax[0].set_title(f"wall of {rows[0]['shards']} shards, {max(r['chunks'] for r in rows)} chunks", fontsize=8)
    save(fig, ax, path)
