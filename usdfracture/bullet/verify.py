"""``usdfracture verify``: round-trip physics and geometry checks of a stage as written (loaded from
the file).

Checks, each with its value, limit and verdict:
- bodies: rigid bodies loaded and their total mass against the masses authored in the stage;
- shards and volume (fractured stages): the shard count and the volume of the shard meshes against
  what the fracture root recorded (a deleted or edited shard fails);
- interpenetration: deepest initial overlap between two bodies (closest-point distance);
- zero-g drift: the intact asset floating for ``seconds`` must not move (numerical artefacts only);
- standing: on a ground plane under gravity with friction 1 the asset must stand; the fewest solver
  iterations of (10, 25, 50, 100, 200, 400) that hold are searched for, starting where the search
  is expected to end (``start_rung``) and stepping down while it stands, up while it does not;
- sliding: the same at friction 0.5, reported, never failed (unbonded shards really slide apart);
  a glued asset (fixed joints) must stand there too, and no bond may break standing;
- drop: dropped from a height, the total energy must not grow (a glued asset: pieces reported);
- finite: every body stays finite.
Limits scale with the asset's size (the largest side of its bounding box, in metres). The stage is
loaded once: bodies, masses and overlaps are measured on its bodies before the glue model joins
them, and the glued scene is reset to its initial state between the physics checks instead of
loaded again. An asset that stands at no setting fails, and its sliding and drop are not run. A run
stops as soon as its verdict is known: a drift ``GIVE_UP`` times its limit fails; for
``REST_SECONDS`` on end, every body at rest (what is left of the run could not move it a tenth of
the limit), or the drift so far plus what the fastest point of any body would add at its speed over
the time left under ``SETTLED_SHARE`` of the limit, passes (``settled``); a drop ends once every
body rests or the energy has stayed at least half the drop's below where it started, falling
(``dissipating``).
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from ..checks.report import check
from ..errors import InputError
from ..checks.masses import mass_property_checks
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
REST_SECONDS = 0.25  # a run stops once its verdict has held this long
SETTLED_SHARE = 0.5  # a run stops when drift so far + fastest point speed x time left stays under this share
DISSIPATED_SHARE = 0.5  # a drop stops when this share of the energy it released is gone, and still going
CHECKS_PER_SECOND = 40
#: a run stops once a body has moved this many times its limit: the verdict is then certain (a loose
#: 50-shard pile at 50 iterations ends 2 s at 2.3 mm per m, having been past 5 on the way: measured)
GIVE_UP = 4.0
LOOSE_SHARDS_PER_ITERATION = 1.0  # loose piles stand at about one iteration per shard (bench: stability)


class _GluedScene:
    """The stage loaded once with the glue model and put back to its initial state for each check
    (poses, velocities, friction, gravity; a ground added since is removed); loaded afresh only
    when a check broke bonds (the bodies are then other ones). inspect(scene): run on the first
    load's bodies, each its own, before the glue joins them (``load``); that load's warnings are
    the user's, later ones are silent."""

    def __init__(self, stage, margin: float, glue_model: str, inspect=None):
        self.stage, self.margin, self.glue_model, self.inspect = stage, margin, glue_model, inspect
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
                if self.inspect is None:
                    warnings.simplefilter("ignore", LoaderWarning)
                self.scene = load(self.stage, margin=self.margin, glue_model=self.glue_model, inspect=self.inspect)
            self.inspect = None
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


def authored_mass(stage) -> float | None:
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


def _point_speeds(scene: Scene) -> np.ndarray:
    """(n,) for each PyBullet body carrying dynamic shards, the fastest any point of it can move,
    m/s: |v| + |w| x its reach (the largest ``half_size`` of the shards it carries, plus the
    distance of their centres from its own for an intact piece)."""
    pb = pybullet()
    reach: dict = {}
    for b in scene.dynamic:
        lever = float(np.linalg.norm(b.offset[0])) if b.offset is not None else 0.0
        reach[b.body_id] = max(reach.get(b.body_id, 0.0), b.half_size + lever)
    out = np.empty(len(reach))
    for k, (body_id, r) in enumerate(sorted(reach.items())):
        v, w = pb.getBaseVelocity(body_id, physicsClientId=scene.client)
        out[k] = math.hypot(*v) + math.hypot(*w) * r
    return out


def _at_rest(scene: Scene, speed: float) -> bool:
    """Every dynamic body moves slower than ``speed`` m/s (and turns slower than that over its size)."""
    pb = pybullet()
    for body_id in {b.body_id for b in scene.dynamic}:
        v, w = pb.getBaseVelocity(body_id, physicsClientId=scene.client)
        if math.hypot(*v) >= speed or math.hypot(*w) * 2.0 >= speed:
            return False
    return True


def settled(drift: float, fastest: float, left: float, limit: float) -> bool:
    """The drift (m) after the run can be told now: what is left of it (``left`` s) at the fastest
    point speed (m/s) keeps it under ``SETTLED_SHARE`` of the limit (m)."""
    return left <= 0 or drift + fastest * left <= SETTLED_SHARE * limit


def _drift(scene: Scene, seconds: float, settings: Settings, limit: float, *, give_up: float = np.inf,
           progress=None, what: str = ""):
    """(largest centre-of-mass displacement in m, all finite, seconds run) after ``seconds``, or as
    soon as a body has moved more than ``give_up`` m (the verdict is then certain) or the verdict
    has held ``REST_SECONDS``: everything at rest (slower than a tenth of ``limit`` over the time
    that was left) or ``settled``. progress(done, total, what) in simulated steps."""
    p0 = scene.com_positions()
    state = dict(finite=True, still=0, drift=0.0, stop=0.0)
    every = max(1, int(settings.hz // CHECKS_PER_SECOND))
    need = max(1, int(math.ceil(REST_SECONDS * settings.hz / every)))
    total = int(round(seconds * settings.hz))

    def watch(step):
        p = scene.com_positions()
        state["finite"] &= bool(np.all(np.isfinite(p)))
        state["drift"] = float(np.linalg.norm(p - p0, axis=1).max()) if len(p) else 0.0
        state["stop"] = step / settings.hz
        left = seconds - step / settings.hz
        fastest = float(_point_speeds(scene).max(initial=0.0))
        rest = (left <= 0 or _at_rest(scene, 0.1 * limit / max(left, 1e-9))
                or settled(state["drift"], fastest, left, limit))
        state["still"] = state["still"] + 1 if rest else 0
        if progress is not None:
            progress(step, total, what)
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
    bodies = scene.dynamic
    if not bodies:
        return 0.0
    pos, rot = scene.base_poses(bodies)
    v, w = scene.base_velocities(bodies)
    mass = np.array([b.mass for b in bodies])
    moments = np.array([b.principal_moments for b in bodies])
    w_body = np.einsum("nji,nj->ni", rot, w)
    return float(0.5 * (mass @ np.einsum("ni,ni->n", v, v)) + 0.5 * np.einsum("ni,ni->", moments * w_body, w_body)
                 - mass @ (pos @ scene.gravity))


def geometry_checks(stage) -> list:
    """Shard count and volume of each fracture root against what it recorded."""
    from ..usd.info import fracture_summary, fracture_roots

    checks = []
    for root in fracture_roots(stage):
        s = fracture_summary(stage, root)
        if s["recorded_shards"] is not None:
            checks.append(check("shards", s["shards"], s["recorded_shards"], s["shards"] == s["recorded_shards"],
                                 f"{root.GetPath()}: against the count it recorded"))
        if s["volume_error"] is not None:
            checks.append(check("volume error", s["volume_error"], VOLUME_TOLERANCE,
                                 s["volume_error"] <= VOLUME_TOLERANCE,
                                 f"{root.GetPath()}: shard meshes against the recorded source volume"))
    return checks


def _loose_checks(stage, scene: Scene):
    """(checks, size m) of the stage's bodies as loaded, each its own (before any glue joins them):
    bodies, mass, interpenetration."""
    if not scene.dynamic:
        return [check("bodies", 0, ">= 1", False, "no dynamic rigid body")], None
    size = _asset_size(scene)
    mass = sum(b.mass for b in scene.dynamic)
    authored = authored_mass(stage)
    mass_ok = authored is None or abs(mass - authored) <= 1e-6 * authored
    pen = _max_penetration(scene, size)
    return [check("bodies", len(scene.dynamic), None, True, f"{len(scene.dynamic)} dynamic bodies"),
            check("total mass kg", mass, authored, mass_ok,
                   "no masses authored" if authored is None else "against the authored masses"),
            check("initial interpenetration m", pen, PENETRATION_PER_M * size, pen <= PENETRATION_PER_M * size,
                   "between any two bodies (loaded loose)")], size


def _zero_g(runs: _GluedScene, seconds, hz, size, progress=None):
    scene = runs.fresh(Settings(hz=hz), gravity=np.zeros(3))
    limit = ZERO_G_DRIFT_PER_M * size
    drift, finite, stop = _drift(scene, seconds, Settings(hz=hz), limit, give_up=GIVE_UP * limit, progress=progress,
                                 what="zero-g drift")
    return check("zero-g drift m", drift, limit, finite and drift <= limit, f"{seconds:g} s floating{_ended(stop, seconds)}")


def _ended(stop: float, seconds: float) -> str:
    """How a run that stopped early says so in its note."""
    return f" (verdict known at {stop:.3g} s)" if stop < seconds else ""


def _on_ground(runs: _GluedScene, settings: Settings, friction: float, seconds: float, size: float, give_up=np.inf,
               progress=None, what=""):
    """(drift m, finite, bonds broken, seconds run) of the asset standing on a ground plane, every
    pair at ``friction``."""
    scene = runs.fresh(settings)
    add_ground(scene, material=Material(friction, friction, 0.0))
    set_friction(scene, friction)
    drift, finite, stop = _drift(scene, seconds, settings, STANDING_DRIFT_PER_M * size, give_up=give_up,
                                 progress=progress, what=what)
    return drift, finite, _broken(scene), stop


def start_rung(shards: int, glued: bool) -> int:
    """Index into ``ITERATION_LADDER`` where the search for the fewest solver iterations that hold
    starts: the first rung for a glued asset (the cluster model stands at 10), and for loose shards
    the rung nearest ``LOOSE_SHARDS_PER_ITERATION`` iterations per shard (measured, bench
    ``stability``: 50 shards stand at 50, 200 at 200; past 400 the top rung)."""
    if glued:
        return 0
    want = shards / LOOSE_SHARDS_PER_ITERATION
    return int(np.argmin([abs(math.log(r / want)) for r in ITERATION_LADDER]))


def fewest_passing(stands, start: int, rungs: int) -> tuple:
    """(rung index, its result) of the fewest rungs that pass, searched from ``start``: down while
    ``stands(i)`` passes, else up until it does (the top rung when none does). stands(i) returns a
    result whose ``[0]`` is True when rung i passes. Each rung is tried at most once."""
    tried = {start: stands(start)}
    i = start
    if tried[i][0]:
        while i > 0:
            tried[i - 1] = stands(i - 1)
            if not tried[i - 1][0]:
                break
            i -= 1
        return i, tried[i]
    while i + 1 < rungs and not tried[i][0]:
        i += 1
        tried[i] = stands(i)
    return i, tried[i]


def _standing(runs: _GluedScene, seconds, hz, size, glued: bool, shards: int, progress=None):
    """Standing at friction 1 with the fewest solver iterations that hold (``fewest_passing``), then
    sliding at 0.5 (not run when it did not stand at 1: a glued asset then fails it); a run
    ``GIVE_UP`` times past the limit stops there (it fails, or for loose shards slides apart).
    Returns (checks, the settings that stood (else the top rung's), whether it stood, finite)."""
    limit = STANDING_DRIFT_PER_M * size

    def stands(i):
        iterations = ITERATION_LADDER[i]
        drift, finite, broken, stop = _on_ground(runs, Settings(hz=hz, iterations=iterations), 1.0, seconds, size,
                                                 give_up=GIVE_UP * limit, progress=progress,
                                                 what=f"standing, {iterations} iterations")
        return finite and drift <= limit, drift, finite, broken, stop

    i, (ok, drift, finite, broken, stop) = fewest_passing(stands, start_rung(shards, glued), len(ITERATION_LADDER))
    iterations = ITERATION_LADDER[i]
    checks = [check("standing drift m", drift, limit, ok,
                     f"friction 1, {iterations} solver iterations{_ended(stop, seconds)}")]
    if glued:
        checks.append(check("bonds broken standing", broken, 0, broken == 0, "a glued asset stands intact"))
    settings = Settings(hz=hz, iterations=iterations)
    if not ok:  # less friction cannot make it stand: not run
        checks.append(check("sliding drift m (friction 0.5)", None, limit if glued else None, not glued,
                             "not run: the asset did not stand at friction 1"))
        return checks, settings, False, finite
    slide, _, broken, stop = _on_ground(runs, settings, 0.5, seconds, size, give_up=GIVE_UP * limit, progress=progress,
                                        what="sliding at friction 0.5")
    gave_up = f" ({GIVE_UP:g}x past the limit at {stop:.3g} s)" if slide > GIVE_UP * limit else ""
    checks.append(sliding_check(slide, limit, glued, broken, _ended(stop, seconds) if glued else gave_up))
    return checks, settings, True, finite


def sliding_check(slide: float, limit: float, glued: bool, broken: int, note: str = "") -> dict:
    """The sliding row (drift m at friction 0.5 against ``limit`` m): a glued asset must stand with
    no bond broken, loose shards are reported only (they really slide apart); ``note`` is added."""
    if glued:
        return check("sliding drift m (friction 0.5)", slide, limit, slide <= limit and broken == 0,
                     f"glued: must stand; {broken} bonds broke{note}")
    return check("sliding drift m (friction 0.5)", slide, None, True,
                 f"reported, not failed: unbonded shards slide apart{note}")


def dissipating(energies: list, e0: float, released: float) -> bool:
    """A landed drop's energies (J, one per check over ``REST_SECONDS``) have all stayed
    ``DISSIPATED_SHARE`` of the released energy below the start ``e0`` and fallen or held from each
    check to the next (within a thousandth of ``released``): what could still appear would have to
    undo that much dissipation."""
    floor = e0 - DISSIPATED_SHARE * released
    tol = 1e-3 * released
    return all(e <= floor for e in energies) and all(b <= a + tol for a, b in zip(energies, energies[1:]))


def _drop(runs: _GluedScene, settings: Settings, seconds, size, height, glued: bool, progress=None):
    """Dropped ``height`` m (default a fifth of its size) on rigid ground: no energy may appear."""
    h = height if height is not None else 0.2 * size
    scene = runs.fresh(settings)
    add_ground(scene, lowest_point(scene) - h, material=Material(1.0, 1.0, 0.0))
    set_friction(scene, 1.0)
    e0 = _energy(scene)
    released = sum(b.mass for b in scene.dynamic) * float(np.linalg.norm(scene.gravity)) * h
    state = dict(peak=-np.inf, finite=True, still=0, stop=seconds, recent=[])
    every = max(1, int(settings.hz // CHECKS_PER_SECOND))
    need = max(1, int(math.ceil(REST_SECONDS * settings.hz / every)))
    fall = math.sqrt(2 * h / max(float(np.linalg.norm(scene.gravity)), 1e-9))
    total = int(round(seconds * settings.hz))

    def watch(step):
        e = _energy(scene)
        state["finite"] &= bool(np.isfinite(e))
        state["peak"] = max(state["peak"], e)
        landed = step / settings.hz > fall
        state["recent"] = (state["recent"] + [e])[-need:] if landed else []
        state["still"] = state["still"] + 1 if landed and _at_rest(scene, 1e-3 * size) else 0
        if progress is not None:
            progress(step, total, "drop")
        done = state["still"] >= need or (len(state["recent"]) == need and dissipating(state["recent"], e0, released))
        if done or not state["finite"]:
            state["stop"] = step / settings.hz
        return not state["finite"] or done

    run(scene, seconds, settings, every=every, record=watch)
    gain = state["peak"] - e0
    checks = [check("drop energy gain J", gain, ENERGY_GAIN * released,
                     state["finite"] and gain <= ENERGY_GAIN * released,
                     f"dropped {h:.3g} m, released {released:.4g} J{_ended(state['stop'], seconds)}")]
    if glued:
        pieces = len(scene.glue.pieces()) if scene.glue is not None else None
        checks.append(check("pieces after the drop", pieces, None, True,
                             f"reported: {_broken(scene)} bonds broke landing"))
    return checks, state["finite"]


def verify(stage_or_path, *, seconds: float = 2.0, hz: float = 240.0, margin: float = 0.001,
           drop_height: float | None = None, glue_model: str = "cluster", progress=None,
           level: str | None = None) -> dict:
    """Run the checks; ``report["ok"]`` is False when any failing check fails. glue_model: the
    loader's model of fixed joints (``load``); bodies, masses and initial overlaps are measured on
    the bodies as loaded, before the glue model joins them (one load serves both).
    progress(done, total, what): the step running (what) and how far it is (done of total
    simulated steps; a run may stop before its total, when its verdict is known).
    level: for a stage with fracture levels, the ``fractureLevel`` variant to check (``chunks`` or
    ``shards``); None checks each in turn, every check's name prefixed by its variant."""
    from ..usd.levelstage import checked_level, selected_level

    Settings(hz=hz).check(seconds)
    if drop_height is not None and not (math.isfinite(drop_height) and drop_height > 0):
        raise InputError(f"the drop height must be a positive number of metres, got {drop_height}")
    say = progress or (lambda done, total, what: None)
    stage = open_stage(stage_or_path)
    variants = checked_level(stage, level)
    if not variants:
        return _verify(stage, seconds, hz, margin, drop_height, glue_model, say)
    checks, notes, sizes = [], [], []
    for name in [level] if level else variants:
        with selected_level(stage, name):
            report = _verify(stage, seconds, hz, margin, drop_height, glue_model,
                             lambda done, total, what, name=name: say(done, total, f"{name}: {what}"))
        checks += [{**c, "name": f"{name}: {c['name']}"} for c in report["checks"]]
        notes += [f"{name}: {n}" for n in report["notes"]]
        sizes.append(report.get("size_m"))
    return dict(ok=all(c["ok"] for c in checks), size_m=sizes[0], checks=checks, notes=notes)


def _verify(stage, seconds: float, hz: float, margin: float, drop_height: float | None, glue_model: str,
            say) -> dict:
    """``verify``'s checks of ``stage`` as it is composed."""
    say(0, 0, "loading, overlaps")
    loose = {}

    def inspect(scene):
        loose["checks"], loose["size"] = _loose_checks(stage, scene)
        loose["notes"] = list(scene.warnings)

    with _GluedScene(stage, margin, glue_model, inspect) as runs:
        scene = runs.fresh(Settings(hz=hz))
        checks, size, notes = loose["checks"], loose["size"], loose["notes"]
        if size is None:
            return dict(ok=False, checks=checks, notes=notes)
        shards = checks[0]["value"]
        checks += geometry_checks(stage)
        checks += mass_property_checks(stage)
        notes += [n for n in scene.warnings if n not in notes]  # how the glue is simulated, if it could not be
        bonds = len(scene.glue.joints) if scene.glue is not None else 0
        if bonds:
            checks.append(check("bonds", bonds, None, True, scene.glue.describe()))
        # in this order: the runs share one world, reset between them, and PyBullet keeps its contacts
        # across a reset, so a run depends on the one before (measured, loose 50 shards: standing at
        # 50 iterations 3.3 mm per m as loaded, 5.5 after floating; floating after standing 1.7 mm
        # per m, over its limit, and 0.5 before it)
        checks.append(_zero_g(runs, seconds, hz, size, say))
        standing, settings, stood, finite = _standing(runs, seconds, hz, size, bool(bonds), shards, say)
        checks += standing
        if stood:
            dropped, finite = _drop(runs, settings, seconds, size, drop_height, bool(bonds), say)
            checks += dropped
        else:  # no solver setting holds it: there is none to drop it with (and it has failed already)
            checks.append(check("drop energy gain J", None, None, True, "not run: the asset did not stand"))
    checks.append(check("finite", finite, True, finite))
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
