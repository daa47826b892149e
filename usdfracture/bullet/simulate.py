"""Run a loaded stage in PyBullet and bake the motion back into USD as time samples."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..geometry import rotations
from ..errors import InputError
from .loader import Scene, load, open_stage
from .materials import Material
from .quiet import pybullet

UP_INDEX = {"X": 0, "Y": 1, "Z": 2}
MAX_SECONDS = 3600.0  #: longest simulation a command runs (simulated seconds)
MAX_STEPS = 10_000_000  #: most steps one run takes (seconds x hz x substeps)


@dataclass
class Settings:
    """Simulation settings: rate (Hz), substeps per step, solver iterations, and the ground plane
    ``simulate`` adds under the asset when the stage has no static collider (``auto``)."""

    hz: float = 240.0
    substeps: int = 1
    iterations: int = 50
    ground: str = "auto"

    def check(self, seconds: float | None = None) -> "Settings":
        """Refuse settings that cannot run or run without end (``InputError``)."""
        if not (isinstance(self.hz, (int, float)) and math.isfinite(self.hz) and 0 < self.hz <= 1e6):
            raise InputError(f"--hz must be a positive number of steps per second (at most 1e6), got {self.hz}")
        if not isinstance(self.substeps, int) or not 1 <= self.substeps <= 1000:
            raise InputError(f"--substeps must be an integer from 1 to 1000, got {self.substeps}")
        if not isinstance(self.iterations, int) or not 1 <= self.iterations <= 100_000:
            raise InputError(f"--iterations must be an integer from 1 to 100000, got {self.iterations}")
        if self.ground not in ("auto", "none"):
            raise InputError(f"--ground must be auto or none, got {self.ground!r}")
        if seconds is not None:
            if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and 0 < seconds <= MAX_SECONDS):
                raise InputError(f"--seconds must be a positive number of seconds, at most {MAX_SECONDS:g}, "
                                 f"got {seconds}")
            if seconds * self.hz * self.substeps > MAX_STEPS:
                raise InputError(f"--seconds {seconds:g} at --hz {self.hz:g} is more than {MAX_STEPS} steps")
        return self


def configure(scene: Scene, settings: Settings) -> None:
    pybullet().setPhysicsEngineParameter(fixedTimeStep=1.0 / settings.hz, numSubSteps=settings.substeps,
                                         numSolverIterations=settings.iterations, deterministicOverlappingPairs=1,
                                         physicsClientId=scene.client)


def lowest_point(scene: Scene) -> float:
    """Lowest point of all dynamic bodies' collision shapes along the up axis (metres), where they
    stand now: the eroded hulls plus PyBullet's margin (a corner eroded and rounded by the margin
    sits above the stage's corner; a ground at the stage's lowest point would let a body resting on
    a corner fall onto it), or the colliders' bounds for round primitives."""
    axis = UP_INDEX[scene.up_axis]
    bodies = scene.dynamic
    if not bodies:
        return 0.0
    pos, rot = scene.base_poses(bodies)
    lows = [float(((h @ r.T)[:, axis] + p[axis]).min()) - b.margin if b.hulls is not None else b.bounds[0][axis]
            for b, p, r in zip(bodies, pos, rot) for h in (b.hulls or [None])]
    return float(min(lows))


def asset_material(scene: Scene) -> Material:
    """The physics material most of the asset's mass has (a fractured asset: its only one)."""
    mass: dict = {}
    for b in scene.dynamic:
        mass[b.material] = mass.get(b.material, 0.0) + b.mass
    return max(mass, key=lambda m: (mass[m], repr(m))) if mass else Material()


def add_ground(scene: Scene, height: float | None = None, *, material: Material | None = None) -> int:
    """A static plane normal to the up axis at ``height`` metres (default: under the lowest body) of
    ``material`` (default: the asset's own, so that touching it leaves every body's coefficients as
    they are: two bodies of one material combine to that material's values)."""
    pb = pybullet()
    axis = UP_INDEX[scene.up_axis]
    if height is None:
        height = lowest_point(scene)
    material = material or asset_material(scene)
    normal = [0.0, 0.0, 0.0]
    normal[axis] = 1.0
    pos = [0.0, 0.0, 0.0]
    pos[axis] = height
    shape = pb.createCollisionShape(pb.GEOM_PLANE, planeNormal=normal, physicsClientId=scene.client)
    body = pb.createMultiBody(0, shape, basePosition=pos, physicsClientId=scene.client)
    scene.static_ids.append(body)
    scene.static_materials[body] = material
    scene.apply_materials(warn=False)
    return body


def set_friction(scene: Scene, friction: float) -> None:
    """Every body and static collider of the scene made of one material of this friction (static and
    dynamic), so every pair touches with exactly ``friction``."""
    pb = pybullet()
    value = math.sqrt(max(friction, 0.0))
    ids = {b.body_id for b in scene.bodies.values()} | set(scene.static_ids)
    for body_id in sorted(ids):
        pb.changeDynamics(body_id, -1, lateralFriction=value, physicsClientId=scene.client)
    scene.friction_switch = None


def fire_projectile(scene: Scene, target, velocity, *, mass: float = 5.0, radius: float = 0.1) -> int:
    """A sphere (kg, m) that starts just outside the asset and flies at ``target`` (m) with ``velocity`` (m/s)."""
    pb = pybullet()
    target = np.asarray(target, float)
    velocity = np.asarray(velocity, float)
    for name, v in (("target", target), ("velocity", velocity)):
        if not np.all(np.isfinite(v)):
            raise InputError(f"the projectile's {name} must be finite numbers, got {v.tolist()}")
    if not (math.isfinite(mass) and mass > 0 and math.isfinite(radius) and radius > 0):
        raise InputError(f"the projectile needs a positive mass and radius (got {mass} kg, {radius} m)")
    speed = float(np.linalg.norm(velocity))
    if speed == 0:
        raise InputError("the projectile needs a non-zero velocity")
    reach = max((b.half_size for b in scene.dynamic), default=0.0) * 2 + radius
    start = target - velocity / speed * (reach + radius)
    shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=radius, physicsClientId=scene.client)
    body = pb.createMultiBody(mass, shape, basePosition=start.tolist(), useMaximalCoordinates=True,
                              physicsClientId=scene.client)
    # continuous collision detection: at 10 m/s and 240 Hz the ball moves 4 cm a step, more than a
    # thin shard; the swept sphere stops it tunnelling through
    pb.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, ccdSweptSphereRadius=0.9 * radius,
                      physicsClientId=scene.client)
    pb.resetBaseVelocity(body, velocity.tolist(), [0, 0, 0], physicsClientId=scene.client)
    return body


def radial_impulse(scene: Scene, centre, impulse: float, radius: float) -> None:
    """Push every dynamic body away from ``centre`` (m) with ``impulse`` N s at the centre, falling off
    linearly to 0 at ``radius`` m (applied as a velocity change, so no step has to carry it; the bonds
    of an intact piece take it first)."""
    centre = np.asarray(centre, float)
    if not (np.all(np.isfinite(centre)) and math.isfinite(impulse) and math.isfinite(radius) and radius > 0):
        raise InputError(f"a radial impulse needs a finite centre and impulse and a positive radius "
                         f"(got {centre.tolist()}, {impulse} N s, {radius} m)")
    pos, _ = scene.base_poses(scene.dynamic)
    impulses = []
    for b, p in zip(scene.dynamic, pos):
        d = p - centre
        dist = float(np.linalg.norm(d))
        if dist >= radius or dist == 0:
            continue
        impulses.append((b, d / dist * impulse * (1.0 - dist / radius)))
    scene.apply_impulses(impulses)


def run(scene: Scene, seconds: float, settings: Settings, *, every: int = 1, record=None) -> int:
    """Step ``seconds`` at ``settings.hz``; call ``record(step)`` every ``every`` steps (and at step
    0), stopping early when it returns True. Returns the number of steps taken."""
    steps = int(round(seconds * settings.hz))
    if record is not None and record(0):
        return 0
    for i in range(1, steps + 1):
        scene.step()
        if record is not None and i % every == 0 and record(i):
            return i
    return steps


DEFAULT_FPS = 60.0  #: time samples per second of a bake, or one per step when the steps are fewer


def sample_rate(fps: float | None, hz: float) -> float:
    """The time samples per second a bake writes: ``fps``, or ``DEFAULT_FPS`` (``hz`` when that is
    lower) when None; refused unless positive and at most the simulation's ``hz``."""
    if fps is None:
        fps = min(DEFAULT_FPS, hz)
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= hz):
        raise InputError(f"--fps must be positive and at most --hz ({hz:g}), got {fps}")
    return float(fps)


def bake(stage_path: str, out: str, *, seconds: float = 3.0, fps: float | None = None, settings: Settings | None = None,
         projectile=None, radial=None, progress=None, glue_model: str = "cluster", level: str | None = None) -> dict:
    """Simulate ``stage_path`` and write the motion to ``out``, a layer that sublayers it (a ``.usdz``
    holds the stage too, so it is self-contained).

    projectile: dict(target=(3,) m, velocity=(3,) m/s, mass=kg, radius=m) or None.
    radial: dict(centre=(3,) m, impulse=N s, radius=m) or None.
    Each rigid body gets ``xformOp:translate:sim`` and ``xformOp:orient:sim`` time samples (and its
    own scale, kept constant) so any USD viewer plays the result; the projectile is baked as a Sphere.
    glue_model: the loader's model of fixed joints (``loader.load``).
    fps: time samples per second (default ``DEFAULT_FPS``, or ``settings.hz`` when that is lower).
    progress(done, total, what): loading, simulating (steps done of total), saving.
    level: for a stage with fracture levels, the ``fractureLevel`` variant simulated and selected in
    ``out``: ``shards`` (default: the leaves glued at their levels' strengths, an intact chunk one
    body in the cluster model until a bond of its own breaks) or ``chunks`` (the chunk bodies and
    their joints, what a plain engine simulates).
    """
    from ..usd.author import check_output_path
    from ..usd.levelstage import SHARDS, checked_level, selected_level

    settings = (settings or Settings()).check(seconds)
    fps = sample_rate(fps, settings.hz)
    check_output_path(stage_path, out)
    say = progress or (lambda done, total, what=None: None)
    say(0, 0, "loading")
    stage = open_stage(stage_path)
    level = (level or SHARDS) if checked_level(stage, level) else None
    if level is not None:
        with selected_level(stage, level):
            return _bake(stage, stage_path, out, seconds, fps, settings, projectile, radial, say, glue_model, level)
    return _bake(stage, stage_path, out, seconds, fps, settings, projectile, radial, say, glue_model, None)


def _bake(stage, stage_path, out, seconds, fps, settings, projectile, radial, say, glue_model, level) -> dict:
    """``bake`` of an opened ``stage`` as composed (``level``: the fractureLevel variant it shows)."""
    from ..usd.save import save_layer

    with load(stage, glue_model=glue_model) as scene:
        if not scene.dynamic:
            raise InputError(f"{stage_path}: no dynamic rigid body to simulate (no UsdPhysics RigidBodyAPI "
                             "with a collider and a positive mass)")
        configure(scene, settings)
        if settings.ground == "auto" and not scene.static_ids:
            add_ground(scene)
        shot = None
        if projectile is not None:
            shot = fire_projectile(scene, projectile["target"], projectile["velocity"],
                                   mass=projectile.get("mass", 5.0), radius=projectile.get("radius", 0.1))
        if radial is not None:
            radial_impulse(scene, radial["centre"], radial["impulse"], radial["radius"])
        every = max(1, int(round(settings.hz / fps)))
        bodies = scene.dynamic
        frames, poses, shots = [], [], []
        total = int(round(seconds * settings.hz))

        def record(step):
            frames.append(step // every)
            poses.append(scene.prim_poses(bodies))
            if shot is not None:
                shots.append(np.asarray(pybullet().getBasePositionAndOrientation(shot, physicsClientId=scene.client)[0]))
            say(step, total, "simulating")

        run(scene, seconds, settings, every=every, record=record)
        mpu = scene.meters_per_unit
    positions = np.stack([p for p, _ in poses], axis=1)  # (bodies, frames, 3)
    quats = np.stack([q for _, q in poses], axis=1)  # (bodies, frames, 4)
    say(0, 0, "saving")
    layer = baked_layer(stage, stage_path, out, [b.path for b in bodies], frames, positions, quats,
                         np.array(shots) / mpu if shots else None, projectile, mpu, fps)
    if level is not None:
        _select_level_in(layer, stage, level)
    save_layer(layer, out, self_contained=out.lower().endswith(".usdz"))
    return dict(out=out, bodies=len(bodies), frames=len(frames), seconds=seconds)


def _select_level_in(layer, stage, level: str) -> None:
    """Author the ``fractureLevel`` selection ``level`` on every fracture root with levels into the
    baked ``layer``: the bake animates that variant's bodies."""
    from pxr import Sdf

    from ..usd.info import fracture_roots
    from ..usd.levelstage import LEVEL_SET

    for root in fracture_roots(stage):
        if root.GetVariantSets().HasVariantSet(LEVEL_SET):
            spec = Sdf.CreatePrimInLayer(layer, root.GetPath())
            spec.variantSelections[LEVEL_SET] = level


def baked_layer(stage, stage_path, out, paths, frames, positions, quats, shots, projectile, mpu, fps):
    """The bake: per body the world poses (positions (n, f, 3) stage units, quaternions (n, f, 4)
    wxyz) turned into its parent's frame, all frames of a body at once."""
    from pxr import Gf, Sdf, Usd, UsdGeom

    layer = Sdf.Layer.CreateAnonymous(".usda")
    if out.lower().endswith(".usdz"):  # flattened into the package when saved
        layer.subLayerPaths.append(os.path.abspath(stage_path))
    else:
        rel = os.path.relpath(os.path.abspath(stage_path), os.path.dirname(os.path.abspath(out)))
        layer.subLayerPaths.append(rel.replace(os.sep, "/"))
    root = layer.pseudoRoot
    for key in ("upAxis", "metersPerUnit", "kilogramsPerUnit"):
        if stage.GetRootLayer().pseudoRoot.HasInfo(key):
            root.SetInfo(key, stage.GetRootLayer().pseudoRoot.GetInfo(key))
    if stage.GetDefaultPrim():
        layer.defaultPrim = stage.GetDefaultPrim().GetName()
    layer.timeCodesPerSecond = fps
    layer.framesPerSecond = fps
    layer.startTimeCode = 0
    layer.endTimeCode = frames[-1] if frames else 0
    T = Sdf.ValueTypeNames
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    with Sdf.ChangeBlock():
        for path, pos, q in zip(paths, positions, quats):
            prim = stage.GetPrimAtPath(path)
            parent = prim.GetParent()
            to_parent = np.linalg.inv(np.array(cache.GetLocalToWorldTransform(parent))) \
                if parent and not parent.IsPseudoRoot() else np.eye(4)
            local = np.array(cache.GetLocalToWorldTransform(prim)) @ to_parent
            scale = np.linalg.norm(local[:3, :3], axis=1)
            # world pose as USD row-vector matrices, then into the parent's frame
            world = np.zeros((len(pos), 4, 4))
            world[:, :3, :3] = np.swapaxes(rotations.matrix(q), 1, 2)
            world[:, 3, :3] = pos
            world[:, 3, 3] = 1.0
            loc = world @ to_parent
            lin = loc[:, :3, :3] / np.linalg.norm(loc[:, :3, :3], axis=2)[:, :, None]
            qw = rotations.quaternion(np.swapaxes(lin, 1, 2))
            spec = Sdf.CreatePrimInLayer(layer, path)
            spec.specifier = Sdf.SpecifierOver
            t = Sdf.AttributeSpec(spec, "xformOp:translate:sim", T.Double3)
            o = Sdf.AttributeSpec(spec, "xformOp:orient:sim", T.Quatf)
            s = Sdf.AttributeSpec(spec, "xformOp:scale:sim", T.Float3)
            s.default = Gf.Vec3f(*map(float, scale))
            order = Sdf.AttributeSpec(spec, "xformOpOrder", T.TokenArray, Sdf.VariabilityUniform)
            order.default = ["xformOp:translate:sim", "xformOp:orient:sim", "xformOp:scale:sim"]
            for f, p, x in zip(frames, loc[:, 3, :3].tolist(), qw.tolist()):
                layer.SetTimeSample(t.path, f, Gf.Vec3d(*p))
                layer.SetTimeSample(o.path, f, Gf.Quatf(*x))
        if projectile is not None and shots is not None:
            base = Sdf.Path(f"/{layer.defaultPrim}" if layer.defaultPrim else "/")
            spec = Sdf.CreatePrimInLayer(layer, base.AppendChild("Projectile"))
            spec.specifier, spec.typeName = Sdf.SpecifierDef, "Sphere"
            r = Sdf.AttributeSpec(spec, "radius", T.Double)
            r.default = float(projectile.get("radius", 0.1)) / mpu
            t = Sdf.AttributeSpec(spec, "xformOp:translate", T.Double3)
            order = Sdf.AttributeSpec(spec, "xformOpOrder", T.TokenArray, Sdf.VariabilityUniform)
            order.default = ["xformOp:translate"]
            for f, p in zip(frames, shots.tolist()):
                layer.SetTimeSample(t.path, f, Gf.Vec3d(*p))
    return layer
