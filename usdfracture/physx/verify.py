"""``usdfracture verify --engine physx``: the checks of ``bullet.verify`` run in PhysX, the stage as
written (ovphysx reads the file itself), with the same limits and report.

- bodies: PhysX's rigid bodies against the stage's dynamic bodies, and its joints against the
  enabled fixed joints; total mass as PhysX holds it against the authored masses;
- shards and volume (fractured stages), from the stage (``bullet.verify.geometry_checks``);
- zero-g drift, standing (friction 1; PhysX's solver position iterations raised from its default
  16 to 32, 64, 128, 255 until it stands), sliding (friction 0.5), drop (energy), finite;
- bonds: broken bonds are inferred (``physx.joints``: a joint's two frames more than 1 % of the
  asset's size or 2 degrees apart), and the widest opening of a joint still intact is reported.
Not measured here: the initial interpenetration (PhysX has no closest-point query in ovphysx 0.7;
the PyBullet engine measures it on the same file).
"""
from __future__ import annotations

import math

import numpy as np

from ..bullet.simulate import Settings
from ..bullet.verify import (CHECKS_PER_SECOND, ENERGY_GAIN, REST_SECONDS, STANDING_DRIFT_PER_M, ZERO_G_DRIFT_PER_M,
                             authored_mass, geometry_checks, sliding_check)
from ..checks.report import check
from ..errors import InputError
from ..usd.levelstage import level_variants, selected_variant
from .joints import BREAK_ANGLE_DEG, BREAK_DISTANCE_PER_M
from .scene import PhysxScene, open_stage, run_gravity
from .setup import Setup

ITERATION_LADDER = (16, 32, 64, 128, 255)  #: PhysX's position iterations tried standing (16: its default)


def watch(run: PhysxScene, seconds: float, limit: float, give_up: float = np.inf):
    """Step ``run`` up to ``seconds``; (largest drift m, all finite, last state). Stops once a body
    has moved more than ``give_up`` m or every body has rested ``REST_SECONDS`` slower than a tenth
    of ``limit`` over the time that was left."""
    every = max(1, int(run.hz // CHECKS_PER_SECOND))
    need = max(1, int(math.ceil(REST_SECONDS * run.hz / every)))
    steps = int(round(seconds * run.hz))
    drift, still, finite, state, done = 0.0, 0, True, run.start, 0
    while done < steps:
        state = run.step(min(every, steps - done))
        done += min(every, steps - done)
        finite = bool(np.all(np.isfinite(state.positions)))
        drift = run.drift(state) if finite else math.inf
        left = seconds - done / run.hz
        rest = left <= 0 or run.at_rest(state, 0.1 * limit / max(left, 1e-9))
        still = still + 1 if rest else 0
        if not finite or drift > give_up or still >= need:
            break
    return drift, finite, state


def _bodies(stage_path, stage, hz):
    """(the bodies, joints and mass checks, the asset's size m, its fixed joints between dynamic bodies)."""
    with PhysxScene(stage_path, Setup(gravity=(0.0, 0.0, 0.0)), hz=hz, stage=stage) as run:
        n, joints, mass = len(run.paths), run.joint_count(), float(run.mass.sum())
        size, bonds = run.size, len(run.frames)
    authored = authored_mass(stage)
    ok = authored is None or abs(mass - authored) <= 1e-6 * authored
    return [check("bodies", n, None, True, f"{n} dynamic bodies in PhysX"),
            check("joints", joints, bonds, joints >= bonds,
                   f"PhysX joints against the {bonds} enabled fixed joints between dynamic bodies"),
            check("total mass kg", mass, authored, ok,
                   "no masses authored" if authored is None else "as PhysX holds it, against the authored masses")], \
        size, bonds


def _zero_g(stage_path, stage, seconds, hz, size):
    limit = ZERO_G_DRIFT_PER_M * size
    with PhysxScene(stage_path, Setup(gravity=(0.0, 0.0, 0.0)), hz=hz, stage=stage) as run:
        drift, finite, _ = watch(run, seconds, limit)
    return check("zero-g drift m", drift, limit, finite and drift <= limit, f"{seconds:g} s floating")


def _on_ground(stage_path, stage, seconds, hz, size, friction, iterations, give_up=np.inf):
    """(drift m, finite, bonds broken, widest intact opening m) standing at ``friction`` on a ground
    at the asset's lowest point."""
    low = PhysxScene(stage_path, hz=hz, stage=stage).lowest
    setup = Setup(ground=low, friction=friction, position_iterations=iterations)
    with PhysxScene(stage_path, setup, hz=hz, stage=stage) as run:
        drift, finite, _ = watch(run, seconds, STANDING_DRIFT_PER_M * size, give_up)
        return drift, finite, run.broken(), run.watch.largest_intact


def _standing(stage_path, stage, seconds, hz, size, glued):
    limit = STANDING_DRIFT_PER_M * size
    for iterations in ITERATION_LADDER:
        drift, finite, broken, opening = _on_ground(stage_path, stage, seconds, hz, size, 1.0, iterations, 4 * limit)
        if finite and drift <= limit:
            break
    checks = [check("standing drift m", drift, limit, finite and drift <= limit,
                     f"friction 1, {iterations} PhysX position iterations")]
    if glued:
        checks.append(check("bonds broken standing", broken, 0, broken == 0,
                             f"a glued asset stands intact; widest intact joint opening {opening:.3g} m"))
    slide, _, broken, _ = _on_ground(stage_path, stage, seconds, hz, size, 0.5, iterations)
    checks.append(sliding_check(slide, limit, glued, broken))
    return checks, iterations


def _drop(stage_path, stage, seconds, hz, size, height, iterations, glued):
    h = height if height is not None else 0.2 * size
    setup = Setup(ground=PhysxScene(stage_path, hz=hz, stage=stage).lowest - h, friction=1.0, position_iterations=iterations)
    g = run_gravity(stage, setup)
    fall = math.sqrt(2 * h / max(float(np.linalg.norm(g)), 1e-9))
    every = max(1, int(hz // CHECKS_PER_SECOND))
    need = max(1, int(math.ceil(REST_SECONDS * hz / every)))
    with PhysxScene(stage_path, setup, hz=hz, stage=stage) as run:
        e0 = run.energy(run.start, g)
        released = float(run.mass.sum()) * float(np.linalg.norm(g)) * h
        peak, finite, still, done, steps = -np.inf, True, 0, 0, int(round(seconds * hz))
        while done < steps:
            state = run.step(every)
            done += every
            e = run.energy(state, g)
            finite &= bool(np.isfinite(e))
            peak = max(peak, e)
            still = still + 1 if done / hz > fall and run.at_rest(state, 1e-3 * size) else 0
            if not finite or still >= need:
                break
        broken, pieces = run.broken(), run.pieces()
    gain = peak - e0
    checks = [check("drop energy gain J", gain, ENERGY_GAIN * released, finite and gain <= ENERGY_GAIN * released,
                     f"dropped {h:.3g} m, released {released:.4g} J")]
    if glued:
        checks.append(check("pieces after the drop", pieces, None, True, f"reported: {broken} bonds broke landing"))
    return checks, finite


def verify(stage_path, *, seconds: float = 2.0, hz: float = 240.0, drop_height: float | None = None) -> dict:
    """The report of ``bullet.verify.verify`` (``ok``, ``checks``, ``notes``, ``size_m``), in PhysX."""
    Settings(hz=hz).check(seconds)
    if drop_height is not None and not (math.isfinite(drop_height) and drop_height > 0):
        raise InputError(f"the drop height must be a positive number of metres, got {drop_height}")
    stage = open_stage(stage_path)
    checks, size, bonds = _bodies(stage_path, stage, hz)
    checks += geometry_checks(stage)
    glued = bonds > 0
    notes = ["engine: NVIDIA PhysX (ovphysx, CPU); initial interpenetration not measured (no closest-point "
             "query; verify with the PyBullet engine measures it)"]
    levels = level_variants(stage)
    if levels:
        notes.append(f"fracture levels: PhysX checks the fractureLevel variant the stage selects "
                     f"({selected_variant(stage)}); "
                     f"verify with the PyBullet engine checks each of {', '.join(levels)}")
    if glued:
        notes.append(f"PhysX reports no broken joints: a joint counts as broken once its two frames are more than "
                     f"{BREAK_DISTANCE_PER_M * size:.3g} m ({BREAK_DISTANCE_PER_M:.0%} of the asset's size) or "
                     f"{BREAK_ANGLE_DEG:g} degrees apart; PhysX breaks a joint on its impulse over one step, so the "
                     f"count after an impact grows with --hz (docs/limits.md: PhysX)")
    checks.append(_zero_g(stage_path, stage, seconds, hz, size))
    standing, iterations = _standing(stage_path, stage, seconds, hz, size, glued)
    checks += standing
    dropped, finite = _drop(stage_path, stage, seconds, hz, size, drop_height, iterations, glued)
    checks += dropped
    checks.append(check("finite", finite, True, finite))
    return dict(ok=all(c["ok"] for c in checks), size_m=size, checks=checks, notes=notes, engine="physx")
