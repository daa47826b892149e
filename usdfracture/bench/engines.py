"""Engines: one glued asset hit the same way in PyBullet's two glue models (cluster, joints) and in
NVIDIA PhysX (its own fixed joints, breaks inferred: ``physx.joints``): broken bonds and pieces
against the energy of the hit, and seconds of wall time per simulated second (``engines.csv``,
``engines.png``). Needs ``usdfracture[physx]``; the PyBullet rows run without it.

Hits, on a concrete asset standing on the ground (z = 0): a ball (mass kg at speed m/s into the
middle of the +X face), a drop (from a height m onto the ground), a radial impulse (N s at the
asset's centre, falling off to 0 at its size). Standing: the glued cube at rest on the ground
(drift, broken bonds, seconds per simulated second; 50 and 1 000 shards).
"""
from __future__ import annotations

import math
import os
import tempfile
import time

import numpy as np

HZ = 240.0
SECONDS = 2.0
#: (kind, amount): ball speed m/s (100 kg, radius 0.15 m), drop height m, radial impulse N s
HITS = (("ball", 5.0), ("ball", 10.0), ("ball", 20.0), ("drop", 0.5), ("drop", 2.0), ("radial", 500.0),
        ("radial", 2000.0))
QUICK_HITS = (("ball", 20.0), ("drop", 2.0), ("radial", 2000.0))
BALL_MASS, BALL_RADIUS = 100.0, 0.15


def asset(folder: str, shape: str, n: int) -> str:
    """A glued concrete asset (2400 kg/m^3) standing on z = 0: ``cube`` (1 m), ``beam`` (2 x 0.3 x
    0.3 m), ``wall`` (2 x 0.2 x 1.5 m high), cut into ``n`` shards (seed 0). Returns its path."""
    from ..build import build
    from .report import concrete_cube
    from .structures import box_stage

    if shape == "cube":
        src = concrete_cube(folder)
    else:
        size = {"beam": (2.0, 0.3, 0.3), "wall": (2.0, 0.2, 1.5)}[shape]
        src = box_stage(os.path.join(folder, f"{shape}.src.usda"), size, (0.0, 0.0, size[2] / 2))
    out = os.path.join(folder, f"{shape}{n}.usdc")
    build(src, n, out=out, seed=0, density=2400.0)
    return out


def radial_energy(com, mass, centre, impulse: float, radius: float) -> float:
    """Kinetic energy (J) the radial impulses would give the bodies (centres (n, 3) m, masses (n,)
    kg) were they free: each ``impulse`` N s x (1 - distance / ``radius``) away from ``centre``."""
    d = np.linalg.norm(np.asarray(com, float) - np.asarray(centre, float), axis=1)
    j = np.where((d > 0) & (d < radius), impulse * (1.0 - d / radius), 0.0)
    return float(np.sum(0.5 * j ** 2 / np.asarray(mass, float)))


def hit_energy(kind: str, amount: float, mass: float, bounds) -> float:
    """Energy (J) a ball or a drop brings (radial: ``radial_energy``)."""
    if kind == "ball":
        return 0.5 * BALL_MASS * amount ** 2
    if kind == "drop":
        return mass * 9.81 * amount
    return math.nan


def _ball(bounds, speed):
    centre = bounds.mean(axis=0)
    return dict(target=[float(bounds[1][0]), float(centre[1]), float(centre[2])], velocity=[-speed, 0.0, 0.0],
                mass=BALL_MASS, radius=BALL_RADIUS)


def run_bullet(path: str, model: str, kind: str, amount: float, seconds: float = SECONDS):
    """(bonds broken, pieces, energy J, wall seconds) of the hit in PyBullet with glue ``model``."""
    from ..bullet import load
    from ..bullet.simulate import Settings, add_ground, configure, fire_projectile, lowest_point, radial_impulse, run

    with load(path, glue_model=model) as scene:
        configure(scene, Settings(hz=HZ, iterations=50))
        lo = np.min([b.bounds[0] for b in scene.dynamic], axis=0)
        hi = np.max([b.bounds[1] for b in scene.dynamic], axis=0)
        bounds = np.array([lo, hi])
        mass = sum(b.mass for b in scene.dynamic)
        energy = hit_energy(kind, amount, mass, bounds)
        add_ground(scene, lowest_point(scene) - (amount if kind == "drop" else 0.0))
        if kind == "ball":
            shot = _ball(bounds, amount)
            fire_projectile(scene, shot["target"], shot["velocity"], mass=shot["mass"], radius=shot["radius"])
        elif kind == "radial":
            centre, radius = bounds.mean(axis=0), float(np.max(hi - lo))
            energy = radial_energy(scene.com_positions(), np.array([b.mass for b in scene.dynamic]), centre, amount,
                                   radius)
            radial_impulse(scene, centre, amount, radius)
        t0 = time.perf_counter()
        run(scene, seconds, Settings(hz=HZ, iterations=50))
        wall = time.perf_counter() - t0
        broken = len(scene.glue.broken_log) if scene.glue is not None else 0
        pieces = len(scene.glue.pieces()) if scene.glue is not None else len(scene.dynamic)
    return broken, pieces, energy, wall


def run_physx(path: str, kind: str, amount: float, seconds: float = SECONDS, iterations: int | None = None,
              every: int = 4, velocity_iterations: int | None = None):
    """(bonds broken, pieces, energy J, wall seconds, [(t s, broken)]) of the hit in PhysX (solver
    iterations: the stage's, or these)."""
    from ..physx.scene import PhysxScene
    from ..physx.simulate import impact_setup

    probe = PhysxScene(path, hz=HZ)
    ground = probe.lowest - (amount if kind == "drop" else 0.0)
    projectile = _ball(probe.bounds, amount) if kind == "ball" else None
    radial = dict(centre=probe.bounds.mean(axis=0), impulse=amount, radius=probe.size) if kind == "radial" else None
    setup = impact_setup(probe, ground, projectile, radial, iterations, velocity_iterations)
    with PhysxScene(path, setup, hz=HZ, stage=probe.stage) as run:
        mass = float(run.mass.sum())
        energy = hit_energy(kind, amount, mass, run.bounds)
        if kind == "radial":
            energy = radial_energy(run.com0, run.mass, radial["centre"], amount, radial["radius"])
        history = []
        t0 = time.perf_counter()
        for _ in range(int(round(seconds * HZ / every))):
            run.step(every)
            history.append((run.time, run.broken()))
        wall = time.perf_counter() - t0
        return run.broken(), run.pieces(), energy, wall, history


def stand_bullet(path: str, model: str, seconds: float):
    """(largest drift m, bonds broken, wall seconds) of the glued asset standing on the ground in PyBullet."""
    from ..bullet import load
    from ..bullet.simulate import Settings, add_ground, configure, run

    with load(path, glue_model=model) as scene:
        settings = Settings(hz=HZ, iterations=50)
        configure(scene, settings)
        add_ground(scene)
        p0 = scene.com_positions()
        t0 = time.perf_counter()
        run(scene, seconds, settings)
        wall = time.perf_counter() - t0
        drift = float(np.linalg.norm(scene.com_positions() - p0, axis=1).max())
        return drift, len(scene.glue.broken_log) if scene.glue is not None else 0, wall


def stand_physx(path: str, seconds: float, iterations: int | None = None, velocity_iterations: int | None = None):
    """(largest drift m, bonds broken, wall seconds) of the glued asset standing on the ground in PhysX."""
    from ..physx.scene import PhysxScene
    from ..physx.setup import Setup

    probe = PhysxScene(path, hz=HZ)
    setup = Setup(ground=probe.lowest, position_iterations=iterations, velocity_iterations=velocity_iterations)
    with PhysxScene(path, setup, hz=HZ, stage=probe.stage) as run:
        t0 = time.perf_counter()
        state = run.step(int(round(seconds * HZ)))
        wall = time.perf_counter() - t0
        return run.drift(state), run.broken(), wall


def settle_time(history, fraction: float = 0.95) -> float:
    """When (s) the broken count first reached ``fraction`` of its final value."""
    final = history[-1][1] if history else 0
    return next((t for t, b in history if b >= fraction * final), 0.0) if final else 0.0


def run_engines_bench(out_dir: str, *, quick: bool = False, repeat: int = 1, echo=print) -> list[dict]:
    from .report import write_csv

    try:
        import ovphysx  # noqa: F401

        physx = True
    except ImportError:
        physx = False
        echo("PhysX rows skipped: pip install 'usdfracture[physx]'")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for shape, n in ([("cube", 50)] if quick else [("cube", 50), ("cube", 200), ("beam", 30), ("wall", 60)]):
            path = asset(tmp, shape, n)
            for kind, amount in (QUICK_HITS if quick else HITS):
                case = dict(asset=f"{shape} {n}", hit=kind, amount=amount)
                for model in ("cluster", "joints"):
                    b, p, e, wall = run_bullet(path, model, kind, amount)
                    rows.append(dict(case, engine=f"pybullet {model}", broken=b, pieces=p, energy_j=e,
                                     s_per_sim_s=wall / SECONDS))
                if physx:
                    b, p, e, wall, history = run_physx(path, kind, amount)
                    rows.append(dict(case, engine="physx", broken=b, pieces=p, energy_j=e, s_per_sim_s=wall / SECONDS,
                                     settled_s=settle_time(history)))
                got = {r["engine"]: r for r in rows[-3:] if r["asset"] == case["asset"] and r["hit"] == kind
                       and r["amount"] == amount}
                echo(f"{shape} {n}, {kind} {amount:g} ({rows[-1]['energy_j']:.4g} J): "
                     + ", ".join(f"{k}: {r['broken']} broken, {r['pieces']} pieces" for k, r in got.items()))
        for n in ([50] if quick else [50, 1000]):
            path = asset(tmp, "cube", n)
            seconds = 1.0 if n <= 200 else 0.25
            for model in ("cluster", "joints"):
                drift, broken, wall = stand_bullet(path, model, seconds)
                rows.append(dict(asset=f"cube {n}", hit="standing", amount=seconds, engine=f"pybullet {model}",
                                 broken=broken, drift_m=drift, s_per_sim_s=wall / seconds))
            if physx:
                drift, broken, wall = stand_physx(path, seconds)
                rows.append(dict(asset=f"cube {n}", hit="standing", amount=seconds, engine="physx", broken=broken,
                                 drift_m=drift, s_per_sim_s=wall / seconds))
            echo(f"cube {n} standing {seconds:g} s: " + ", ".join(
                f"{r['engine']}: drift {r['drift_m'] * 1e3:.3f} mm, {r['broken']} broken, {r['s_per_sim_s']:.2f} s per s"
                for r in rows[-3:] if r["hit"] == "standing" and r["asset"] == f"cube {n}"))
    write_csv(os.path.join(out_dir, "engines.csv"), rows)
    _chart(rows, os.path.join(out_dir, "engines.png"))
    return rows


def _chart(rows, path):
    from .report import figure, save

    fig, ax = figure(10, 4.2, ncols=2)
    for engine, marker in (("pybullet cluster", "s"), ("pybullet joints", "o"), ("physx", "^")):
        r = [x for x in rows if x["engine"] == engine and x["asset"] == rows[0]["asset"] and x["hit"] != "standing"]
        ax[0].plot([x["energy_j"] for x in r], [x["broken"] for x in r], marker, label=engine)
        ax[1].plot([x["energy_j"] for x in r], [x["pieces"] for x in r], marker, label=engine)
    from matplotlib.ticker import NullFormatter

    for a, what in zip(ax, ("bonds broken", "pieces")):
        a.set_xscale("log")
        a.xaxis.set_minor_formatter(NullFormatter())
        a.set_xlabel("energy of the hit (J)")
        a.set_ylabel(what)
        a.set_title(f"{rows[0]['asset']} shards: {what} after a hit")
    save(fig, ax, path)
