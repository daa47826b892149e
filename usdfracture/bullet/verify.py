"""``usdfracture verify``: round-trip physics checks of a stage as written (loaded from the file).

Checks, each with its value, limit and verdict:
- bodies: rigid bodies loaded and their total mass against the masses authored in the stage;
- interpenetration: deepest initial overlap between two bodies (closest-point distance);
- zero-g drift: the intact asset floating for ``seconds`` must not move (numerical artefacts only);
- standing: on a ground plane under gravity with friction 1 the asset must stand; solver iterations
  are raised (10, 25, 50, 100, 200, 400) until it does, and the fewest that pass are reported;
- sliding: the same at friction 0.5, reported, never failed (unbonded shards really slide apart);
  a glued asset (fixed joints) must stand there too, and no bond may break standing;
- drop: dropped from a height, the total energy must not grow (a glued asset: pieces reported);
- finite: every body stays finite.
Limits scale with the asset's size (the largest side of its bounding box, in metres).
"""
from __future__ import annotations

import warnings

import numpy as np

from .quiet import pybullet

from .loader import LoaderWarning, Scene, load, open_stage
from .simulate import Settings, add_ground, configure, run, set_friction

ZERO_G_DRIFT_PER_M = 1e-3
STANDING_DRIFT_PER_M = 5e-3
PENETRATION_PER_M = 1e-4
ENERGY_GAIN = 0.01  # of the potential energy released by the drop
ITERATION_LADDER = (10, 25, 50, 100, 200, 400)  # glued (cluster) assets stand at 10, loose ones need 50+


def _check(name, value, limit, ok, note=""):
    return dict(name=name, value=value, limit=limit, ok=bool(ok), note=note)


def _asset_size(scene: Scene) -> float:
    lo = np.min([b.bounds[0] for b in scene.dynamic], axis=0)
    hi = np.max([b.bounds[1] for b in scene.dynamic], axis=0)
    return float(np.max(hi - lo))


def _authored_mass(stage) -> float | None:
    from pxr import UsdPhysics

    total, any_mass = 0.0, False
    for prim in stage.Traverse():
        if prim.HasAPI(UsdPhysics.RigidBodyAPI) and prim.HasAPI(UsdPhysics.MassAPI):
            enabled = UsdPhysics.RigidBodyAPI(prim).GetRigidBodyEnabledAttr().Get()
            m = UsdPhysics.MassAPI(prim).GetMassAttr().Get()
            if enabled is not False and m:
                total += float(m)
                any_mass = True
    return total * UsdPhysics.GetStageKilogramsPerUnit(stage) if any_mass else None


def _fresh(stage, margin, glue) -> Scene:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LoaderWarning)
        return load(stage, margin=margin, glue=glue)


def _drift(scene: Scene, seconds: float, settings: Settings, give_up: float = np.inf) -> tuple[float, bool]:
    """(largest centre-of-mass displacement in m, all finite) after ``seconds``, or as soon as a
    body has moved more than ``give_up`` m (the verdict is then certain and the rest is wasted)."""
    p0 = scene.com_positions()
    finite = True

    def watch(_):
        nonlocal finite
        p = scene.com_positions()
        finite &= bool(np.all(np.isfinite(p)))
        return not finite or float(np.linalg.norm(p - p0, axis=1).max()) > give_up

    run(scene, seconds, settings, every=max(1, int(settings.hz // 10)), record=watch)
    p1 = scene.com_positions()
    return float(np.linalg.norm(p1 - p0, axis=1).max()), finite and bool(np.all(np.isfinite(p1)))


def _drift_on_ground(stage, margin, glue, settings: Settings, friction: float, seconds: float, give_up=np.inf):
    """(drift m, finite, bonds broken) of the asset standing on a ground plane with the given friction."""
    scene = _fresh(stage, margin, glue)
    configure(scene, settings)
    add_ground(scene, friction=1.0, restitution=0.0)  # Bullet multiplies frictions: the body's counts
    set_friction(scene, friction)
    try:
        drift, finite = _drift(scene, seconds, settings, give_up)
        return drift, finite, _broken(scene)
    finally:
        scene.disconnect()


def _broken(scene: Scene) -> int:
    return len(scene.glue.broken_log) if scene.glue is not None else 0


def _max_penetration(scene: Scene, size: float) -> float:
    """Deepest overlap (m, >= 0) between any two dynamic bodies whose bounds touch (a loose scene:
    every body its own)."""
    pb = pybullet()

    bodies = scene.dynamic
    lo = np.array([b.bounds[0] for b in bodies])
    hi = np.array([b.bounds[1] for b in bodies])
    pad = 1e-3 * size
    deepest = 0.0
    for i in range(len(bodies)):
        near = np.flatnonzero(np.all((lo[i + 1:] <= hi[i] + pad) & (hi[i + 1:] >= lo[i] - pad), axis=1)) + i + 1
        for j in near:
            pts = pb.getClosestPoints(bodies[i].body_id, bodies[j].body_id, pad, physicsClientId=scene.client)
            if pts:
                deepest = max(deepest, -min(p[8] for p in pts))
    return deepest


def _energy(scene: Scene) -> float:
    """Kinetic plus potential energy (J) of the dynamic bodies, potential measured along -gravity."""
    pb = pybullet()

    g = scene.gravity
    e = 0.0
    for b in scene.dynamic:
        pos, orn = scene.base_pose(b)
        v, w = scene.base_velocity(b)
        rot = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        w_body = rot.T @ np.asarray(w)
        e += 0.5 * b.mass * float(np.dot(v, v)) + 0.5 * float(np.dot(b.inertia * w_body, w_body))
        e -= b.mass * float(np.dot(g, pos))
    return e


def verify(stage_or_path, *, seconds: float = 2.0, hz: float = 240.0, margin: float = 0.001,
           drop_height: float | None = None, glue: str = "cluster") -> dict:
    """Run the checks; ``report["ok"]`` is False when any failing check fails. glue: the loader's
    model of fixed joints (``load``); bodies, masses and initial overlaps are measured loose."""
    pb = pybullet()

    stage = open_stage(stage_or_path)
    checks = []
    scene = load(stage, margin=margin, glue="none")
    notes = list(scene.warnings)
    try:
        if not scene.dynamic:
            return dict(ok=False, checks=[_check("bodies", 0, ">= 1", False, "no dynamic rigid body")], notes=notes)
        size = _asset_size(scene)
        mass = sum(b.mass for b in scene.dynamic)
        authored = _authored_mass(stage)
        mass_ok = authored is None or abs(mass - authored) <= 1e-6 * authored
        checks.append(_check("bodies", len(scene.dynamic), None, True, f"{len(scene.dynamic)} dynamic bodies"))
        checks.append(_check("total mass kg", mass, authored, mass_ok,
                             "no masses authored" if authored is None else "against the authored masses"))
        pen = _max_penetration(scene, size)
        checks.append(_check("initial interpenetration m", pen, PENETRATION_PER_M * size,
                             pen <= PENETRATION_PER_M * size, "between any two bodies (loaded loose)"))
    finally:
        scene.disconnect()

    base = Settings(hz=hz)
    # zero gravity: nothing may move
    scene = _fresh(stage, margin, glue)
    notes += [n for n in scene.warnings if n not in notes]  # how the glue is simulated, if it could not be
    bonds = len(scene.glue.joints) if scene.glue is not None else 0
    if bonds:
        checks.append(_check("bonds", bonds, None, True, scene.glue.describe()))
    configure(scene, base)
    pb.setGravity(0, 0, 0, physicsClientId=scene.client)
    drift, finite = _drift(scene, seconds, base)
    scene.disconnect()
    checks.append(_check("zero-g drift m", drift, ZERO_G_DRIFT_PER_M * size, finite and drift <= ZERO_G_DRIFT_PER_M * size,
                         f"{seconds:g} s floating"))

    # standing on the ground with friction 1, with as many solver iterations as it takes
    for iterations in ITERATION_LADDER:
        drift, ok_finite, broken = _drift_on_ground(stage, margin, glue, Settings(hz=hz, iterations=iterations), 1.0,
                                                    seconds, give_up=4 * STANDING_DRIFT_PER_M * size)
        if ok_finite and drift <= STANDING_DRIFT_PER_M * size:
            break
    checks.append(_check("standing drift m", drift, STANDING_DRIFT_PER_M * size,
                         ok_finite and drift <= STANDING_DRIFT_PER_M * size,
                         f"friction 1, {iterations} solver iterations"))
    if bonds:
        checks.append(_check("bonds broken standing", broken, 0, broken == 0, "a glued asset stands intact"))

    # sliding at friction 0.5: reported only (failed for a glued asset, which must stand)
    settings = Settings(hz=hz, iterations=iterations)
    slide, _, broken = _drift_on_ground(stage, margin, glue, settings, 0.5, seconds)
    if bonds:
        checks.append(_check("sliding drift m (friction 0.5)", slide, STANDING_DRIFT_PER_M * size,
                             slide <= STANDING_DRIFT_PER_M * size and broken == 0,
                             f"glued: must stand; {broken} bonds broke"))
    else:
        checks.append(_check("sliding drift m (friction 0.5)", slide, None, True,
                             "reported, not failed: unbonded shards slide apart"))

    # drop: energy must not grow
    h = drop_height if drop_height is not None else 0.2 * size
    scene = _fresh(stage, margin, glue)
    configure(scene, settings)
    from .simulate import lowest_point

    add_ground(scene, lowest_point(scene) - h, friction=1.0, restitution=0.0)
    e0 = _energy(scene)
    released = sum(b.mass for b in scene.dynamic) * float(np.linalg.norm(scene.gravity)) * h
    peak = -np.inf
    finite = True

    def watch(_):
        nonlocal peak, finite
        e = _energy(scene)
        finite &= bool(np.isfinite(e))
        peak = max(peak, e)

    run(scene, seconds, settings, every=2, record=watch)
    pieces = len(scene.glue.pieces()) if scene.glue is not None else None
    dropped_bonds = _broken(scene)
    scene.disconnect()
    gain = peak - e0
    checks.append(_check("drop energy gain J", gain, ENERGY_GAIN * released, finite and gain <= ENERGY_GAIN * released,
                         f"dropped {h:.3g} m, released {released:.4g} J"))
    if bonds:
        checks.append(_check("pieces after the drop", pieces, None, True,
                             f"reported: {dropped_bonds} of {bonds} bonds broke landing"))
    checks.append(_check("finite", finite, True, finite))
    return dict(ok=all(c["ok"] for c in checks), size_m=size, checks=checks, notes=notes)


def format_report(report: dict) -> str:
    lines = []
    for c in report["checks"]:
        limit = "" if c["limit"] is None else f" (limit {c['limit']:.4g})" if isinstance(c["limit"], float) else ""
        value = f"{c['value']:.4g}" if isinstance(c["value"], float) else str(c["value"])
        lines.append(f"{'ok  ' if c['ok'] else 'FAIL'} {c['name']}: {value}{limit}  {c['note']}".rstrip())
    for n in report.get("notes", []):
        lines.append(f"note {n}")
    lines.append("PASS" if report["ok"] else "FAIL")
    return "\n".join(lines)
