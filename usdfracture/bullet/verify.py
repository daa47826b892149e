"""``usdfracture verify``: round-trip physics and geometry checks of a stage as written (loaded from
the file).

Checks, each with its value, limit and verdict:
- bodies: rigid bodies loaded and their total mass against the masses authored in the stage;
- shards and volume (fractured stages): the shard count and the volume of the shard meshes against
  what the fracture root recorded (a deleted or edited shard fails);
- interpenetration: deepest initial overlap between two bodies (closest-point distance);
- zero-g drift: the intact asset floating for ``seconds`` must not move (numerical artefacts only);
- standing: on a ground plane under gravity with friction 1 the asset must stand; solver iterations
  are raised (10, 25, 50, 100, 200, 400) until it does, and the fewest that pass are reported;
- sliding: the same at friction 0.5, reported, never failed (unbonded shards really slide apart);
  a glued asset (fixed joints) must stand there too, and no bond may break standing;
- drop: dropped from a height, the total energy must not grow (a glued asset: pieces reported);
- finite: every body stays finite.
Limits scale with the asset's size (the largest side of its bounding box, in metres). One scene is
loaded loose (bodies, masses, overlaps) and one with the glue model; the latter is reset to its
initial state between the physics checks instead of loaded again, and a run stops as soon as every
body has rested for ``REST_SECONDS`` (what is left of it could not move the asset past a tenth of
its limit).
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from ..errors import InputError
from ..masscheck import mass_property_checks
from .loader import LoaderWarning, Scene, load, open_stage
from .materials import Material
from .quiet import pybullet
from .simulate import Settings, add_ground, configure, lowest_point, run, set_friction

ZERO_G_DRIFT_PER_M = 1e-3
STANDING_DRIFT_PER_M = 5e-3
PENETRATION_PER_M = 1e-4
ENERGY_GAIN = 0.01  # of the potential energy released by the drop
ITERATION_LADDER = (10, 25, 50, 100, 200, 400)  # glued (cluster) assets stand at 10, loose ones need 50+
VOLUME_TOLERANCE = 1e-5  # shard volumes (float32 points) against the recorded source volume
REST_SECONDS = 0.25  # a run stops once every body has been at rest this long
CHECKS_PER_SECOND = 40


def _check(name, value, limit, ok, note=""):
    return dict(name=name, value=value, limit=limit, ok=bool(ok), note=note)


class _GluedScene:
    """The stage loaded once with the glue model and put back to its initial state for each check
    (poses, velocities, friction, gravity; a ground added since is removed); loaded afresh only
    when a check broke bonds (the bodies are then other ones)."""

    def __init__(self, stage, margin: float, glue_model: str):
        self.stage, self.margin, self.glue_model = stage, margin, glue_model
        self.scene = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.scene is not None:
            self.scene.disconnect()

    def fresh(self, settings: Settings, gravity=None) -> Scene:
        pb = pybullet()
        broken = self.scene is not None and self.scene.glue is not None and self.scene.glue.broken_log
        if self.scene is None or broken:
            if self.scene is not None:
                self.scene.disconnect()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LoaderWarning)
                self.scene = load(self.stage, margin=self.margin, glue_model=self.glue_model)
            self.initial = _state(self.scene)
        else:
            _restore(self.scene, self.initial)
        configure(self.scene, settings)
        g = self.scene.gravity if gravity is None else gravity
        pb.setGravity(*g, physicsClientId=self.scene.client)
        return self.scene


def _state(scene: Scene):
    """What ``_restore`` puts back: every PyBullet body's pose, velocity and friction, the static ids."""
    pb = pybullet()
    c = scene.client
    bodies = [pb.getBodyUniqueId(k, physicsClientId=c) for k in range(pb.getNumBodies(physicsClientId=c))]
    return dict(static=list(scene.static_ids), switch=scene.friction_switch,
                bodies=[(b, pb.getBasePositionAndOrientation(b, physicsClientId=c), pb.getBaseVelocity(b, physicsClientId=c),
                         pb.getDynamicsInfo(b, -1, physicsClientId=c)[1]) for b in bodies])


def _restore(scene: Scene, state) -> None:
    pb = pybullet()
    c = scene.client
    known = {b for b, *_ in state["bodies"]}
    for b in list(scene.static_ids):
        if b not in known:
            pb.removeBody(b, physicsClientId=c)
    scene.static_ids[:] = state["static"]
    for b, (pos, orn), (v, w), friction in state["bodies"]:
        pb.resetBasePositionAndOrientation(b, pos, orn, physicsClientId=c)
        pb.resetBaseVelocity(b, v, w, physicsClientId=c)
        pb.changeDynamics(b, -1, lateralFriction=friction, physicsClientId=c)
    scene.friction_switch = state["switch"]
    if scene.friction_switch is not None:
        scene.friction_switch.resting.clear()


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


def _at_rest(scene: Scene, speed: float) -> bool:
    """Every dynamic body moves slower than ``speed`` m/s (and turns slower than that over its size)."""
    pb = pybullet()
    for body_id in {b.body_id for b in scene.dynamic}:
        v, w = pb.getBaseVelocity(body_id, physicsClientId=scene.client)
        if math.hypot(*v) >= speed or math.hypot(*w) * 2.0 >= speed:
            return False
    return True


def _drift(scene: Scene, seconds: float, settings: Settings, limit: float, *, give_up: float = np.inf):
    """(largest centre-of-mass displacement in m, all finite, seconds run) after ``seconds``, or as
    soon as a body has moved more than ``give_up`` m (the verdict is then certain) or everything has
    rested ``REST_SECONDS`` slower than a tenth of ``limit`` over the time that was left."""
    p0 = scene.com_positions()
    state = dict(finite=True, still=0, drift=0.0, stop=0.0)
    every = max(1, int(settings.hz // CHECKS_PER_SECOND))
    need = max(1, int(math.ceil(REST_SECONDS * settings.hz / every)))

    def watch(step):
        p = scene.com_positions()
        state["finite"] &= bool(np.all(np.isfinite(p)))
        state["drift"] = float(np.linalg.norm(p - p0, axis=1).max()) if len(p) else 0.0
        state["stop"] = step / settings.hz
        left = seconds - step / settings.hz
        rest = left <= 0 or _at_rest(scene, 0.1 * limit / max(left, 1e-9))
        state["still"] = state["still"] + 1 if rest else 0
        return not state["finite"] or state["drift"] > give_up or (step > 0 and state["still"] >= need)

    run(scene, seconds, settings, every=every, record=watch)
    return state["drift"], state["finite"], state["stop"]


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
    g = scene.gravity
    pos, rot = scene.base_poses(scene.dynamic)
    e = 0.0
    for b, p, r in zip(scene.dynamic, pos, rot):
        v, w = scene.base_velocity(b)
        w_body = r.T @ np.asarray(w)
        e += 0.5 * b.mass * float(np.dot(v, v)) + 0.5 * float(np.dot(b.principal_moments * w_body, w_body))
        e -= b.mass * float(np.dot(g, p))
    return e


def _geometry_checks(stage) -> list:
    """Shard count and volume of each fracture root against what it recorded."""
    from ..info import fracture_summary, fracture_roots

    checks = []
    for root in fracture_roots(stage):
        s = fracture_summary(stage, root)
        if s["recorded_shards"] is not None:
            checks.append(_check("shards", s["shards"], s["recorded_shards"], s["shards"] == s["recorded_shards"],
                                 f"{root.GetPath()}: against the count it recorded"))
        if s["volume_error"] is not None:
            checks.append(_check("volume error", s["volume_error"], VOLUME_TOLERANCE,
                                 s["volume_error"] <= VOLUME_TOLERANCE,
                                 f"{root.GetPath()}: shard meshes against the recorded source volume"))
    return checks


def _loose_checks(stage, margin: float):
    """(checks, notes, size m) from the stage loaded loose: bodies, mass, interpenetration."""
    with load(stage, margin=margin, glue_model="none") as scene:
        notes = list(scene.warnings)
        if not scene.dynamic:
            return [_check("bodies", 0, ">= 1", False, "no dynamic rigid body")], notes, None
        size = _asset_size(scene)
        mass = sum(b.mass for b in scene.dynamic)
        authored = _authored_mass(stage)
        mass_ok = authored is None or abs(mass - authored) <= 1e-6 * authored
        pen = _max_penetration(scene, size)
        return [_check("bodies", len(scene.dynamic), None, True, f"{len(scene.dynamic)} dynamic bodies"),
                _check("total mass kg", mass, authored, mass_ok,
                       "no masses authored" if authored is None else "against the authored masses"),
                _check("initial interpenetration m", pen, PENETRATION_PER_M * size, pen <= PENETRATION_PER_M * size,
                       "between any two bodies (loaded loose)")], notes, size


def _zero_g(runs: _GluedScene, seconds, hz, size):
    scene = runs.fresh(Settings(hz=hz), gravity=np.zeros(3))
    limit = ZERO_G_DRIFT_PER_M * size
    drift, finite, _ = _drift(scene, seconds, Settings(hz=hz), limit)
    return _check("zero-g drift m", drift, limit, finite and drift <= limit, f"{seconds:g} s floating")


def _on_ground(runs: _GluedScene, settings: Settings, friction: float, seconds: float, size: float, give_up=np.inf):
    """(drift m, finite, bonds broken) of the asset standing on a ground plane, every pair at ``friction``."""
    scene = runs.fresh(settings)
    add_ground(scene, material=Material(friction, friction, 0.0))
    set_friction(scene, friction)
    drift, finite, _ = _drift(scene, seconds, settings, STANDING_DRIFT_PER_M * size, give_up=give_up)
    return drift, finite, _broken(scene)


def _standing(runs: _GluedScene, seconds, hz, size, glued: bool):
    """Standing at friction 1 with the fewest solver iterations that hold, then sliding at 0.5."""
    limit = STANDING_DRIFT_PER_M * size
    for iterations in ITERATION_LADDER:
        drift, finite, broken = _on_ground(runs, Settings(hz=hz, iterations=iterations), 1.0, seconds, size,
                                           give_up=4 * limit)
        if finite and drift <= limit:
            break
    checks = [_check("standing drift m", drift, limit, finite and drift <= limit,
                     f"friction 1, {iterations} solver iterations")]
    if glued:
        checks.append(_check("bonds broken standing", broken, 0, broken == 0, "a glued asset stands intact"))
    settings = Settings(hz=hz, iterations=iterations)
    slide, _, broken = _on_ground(runs, settings, 0.5, seconds, size)
    if glued:
        checks.append(_check("sliding drift m (friction 0.5)", slide, limit, slide <= limit and broken == 0,
                             f"glued: must stand; {broken} bonds broke"))
    else:
        checks.append(_check("sliding drift m (friction 0.5)", slide, None, True,
                             "reported, not failed: unbonded shards slide apart"))
    return checks, settings


def _drop(runs: _GluedScene, settings: Settings, seconds, size, height, glued: bool):
    """Dropped ``height`` m (default a fifth of its size) on rigid ground: no energy may appear."""
    h = height if height is not None else 0.2 * size
    scene = runs.fresh(settings)
    add_ground(scene, lowest_point(scene) - h, material=Material(1.0, 1.0, 0.0))
    set_friction(scene, 1.0)
    e0 = _energy(scene)
    released = sum(b.mass for b in scene.dynamic) * float(np.linalg.norm(scene.gravity)) * h
    state = dict(peak=-np.inf, finite=True, still=0)
    every = max(1, int(settings.hz // CHECKS_PER_SECOND))
    need = max(1, int(math.ceil(REST_SECONDS * settings.hz / every)))
    fall = math.sqrt(2 * h / max(float(np.linalg.norm(scene.gravity)), 1e-9))

    def watch(step):
        e = _energy(scene)
        state["finite"] &= bool(np.isfinite(e))
        state["peak"] = max(state["peak"], e)
        landed = step / settings.hz > fall
        state["still"] = state["still"] + 1 if landed and _at_rest(scene, 1e-3 * size) else 0
        return not state["finite"] or state["still"] >= need

    run(scene, seconds, settings, every=every, record=watch)
    gain = state["peak"] - e0
    checks = [_check("drop energy gain J", gain, ENERGY_GAIN * released,
                     state["finite"] and gain <= ENERGY_GAIN * released, f"dropped {h:.3g} m, released {released:.4g} J")]
    if glued:
        pieces = len(scene.glue.pieces()) if scene.glue is not None else None
        checks.append(_check("pieces after the drop", pieces, None, True,
                             f"reported: {_broken(scene)} bonds broke landing"))
    return checks, state["finite"]


def verify(stage_or_path, *, seconds: float = 2.0, hz: float = 240.0, margin: float = 0.001,
           drop_height: float | None = None, glue_model: str = "cluster") -> dict:
    """Run the checks; ``report["ok"]`` is False when any failing check fails. glue_model: the
    loader's model of fixed joints (``load``); bodies, masses and initial overlaps are measured loose."""
    Settings(hz=hz).check(seconds)
    if drop_height is not None and not (math.isfinite(drop_height) and drop_height > 0):
        raise InputError(f"the drop height must be a positive number of metres, got {drop_height}")
    stage = open_stage(stage_or_path)
    checks, notes, size = _loose_checks(stage, margin)
    if size is None:
        return dict(ok=False, checks=checks, notes=notes)
    checks += _geometry_checks(stage)
    checks += mass_property_checks(stage)
    with _GluedScene(stage, margin, glue_model) as runs:
        scene = runs.fresh(Settings(hz=hz))
        notes += [n for n in scene.warnings if n not in notes]  # how the glue is simulated, if it could not be
        bonds = len(scene.glue.joints) if scene.glue is not None else 0
        if bonds:
            checks.append(_check("bonds", bonds, None, True, scene.glue.describe()))
        checks.append(_zero_g(runs, seconds, hz, size))
        standing, settings = _standing(runs, seconds, hz, size, bool(bonds))
        checks += standing
        dropped, finite = _drop(runs, settings, seconds, size, drop_height, bool(bonds))
        checks += dropped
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
