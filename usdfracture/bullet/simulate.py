"""Run a loaded stage in PyBullet and bake the motion back into USD as time samples."""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .quiet import pybullet

from ..errors import InputError
from .loader import Scene, load, open_stage

UP_INDEX = {"X": 0, "Y": 1, "Z": 2}


@dataclass
class Settings:
    """Simulation settings: rate (Hz), substeps per step, solver iterations, ground plane friction."""

    hz: float = 240.0
    substeps: int = 1
    iterations: int = 50
    ground: str = "auto"  # "auto": add a plane under the asset when the stage has no static collider
    ground_friction: float = 1.0
    ground_restitution: float = 1.0  # Bullet multiplies restitutions: 1 leaves the body's own

    def check(self) -> "Settings":
        if not (self.hz > 0 and np.isfinite(self.hz)):
            raise InputError(f"--hz must be positive, got {self.hz}")
        if self.substeps < 1 or self.iterations < 1:
            raise InputError("--substeps and --iterations must be at least 1")
        if self.ground not in ("auto", "none"):
            raise InputError(f"--ground must be auto or none, got {self.ground!r}")
        return self


def configure(scene: Scene, settings: Settings) -> None:
    pb = pybullet()

    pb.setPhysicsEngineParameter(fixedTimeStep=1.0 / settings.hz, numSubSteps=settings.substeps,
                                 numSolverIterations=settings.iterations, deterministicOverlappingPairs=1,
                                 physicsClientId=scene.client)


def lowest_point(scene: Scene) -> float:
    """Lowest point of all dynamic bodies' colliders along the up axis (metres), as loaded."""
    axis = UP_INDEX[scene.up_axis]
    lows = [b.bounds[0][axis] for b in scene.dynamic]
    return float(min(lows)) if lows else 0.0


def add_ground(scene: Scene, height: float | None = None, *, friction: float = 1.0, restitution: float = 1.0) -> int:
    """A static plane normal to the up axis at ``height`` metres (default: under the lowest body)."""
    pb = pybullet()

    axis = UP_INDEX[scene.up_axis]
    if height is None:
        height = lowest_point(scene)
    normal = [0.0, 0.0, 0.0]
    normal[axis] = 1.0
    pos = [0.0, 0.0, 0.0]
    pos[axis] = height
    shape = pb.createCollisionShape(pb.GEOM_PLANE, planeNormal=normal, physicsClientId=scene.client)
    body = pb.createMultiBody(0, shape, basePosition=pos, physicsClientId=scene.client)
    pb.changeDynamics(body, -1, lateralFriction=friction, restitution=restitution, physicsClientId=scene.client)
    scene.static_ids.append(body)
    return body


def set_friction(scene: Scene, friction: float) -> None:
    pb = pybullet()

    for b in list(scene.bodies.values()):
        pb.changeDynamics(b.body_id, -1, lateralFriction=friction, physicsClientId=scene.client)


def fire_projectile(scene: Scene, target, velocity, *, mass: float = 5.0, radius: float = 0.1) -> int:
    """A sphere (kg, m) that starts just outside the asset and flies at ``target`` (m) with ``velocity`` (m/s)."""
    pb = pybullet()

    target = np.asarray(target, float)
    velocity = np.asarray(velocity, float)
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
    impulses = []
    for b in scene.dynamic:
        d = scene.base_pose(b)[0] - centre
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


def bake(stage_path: str, out: str, *, seconds: float = 3.0, fps: float = 60.0, settings: Settings | None = None,
         projectile=None, radial=None, progress=None, glue: str = "cluster") -> dict:
    """Simulate ``stage_path`` and write the motion to ``out``, a layer that sublayers it.

    projectile: dict(target=(3,) m, velocity=(3,) m/s, mass=kg, radius=m) or None.
    radial: dict(centre=(3,) m, impulse=N s, radius=m) or None.
    Each rigid body gets ``xformOp:translate:sim`` and ``xformOp:orient:sim`` time samples (and its
    own scale, kept constant) so any USD viewer plays the result; the projectile is baked as a Sphere.
    glue: the loader's model of fixed joints (``loader.load``).
    """
    pb = pybullet()

    settings = (settings or Settings()).check()
    if seconds <= 0 or fps <= 0:
        raise InputError("--seconds and --fps must be positive")
    from ..author import check_output_path, save_layer

    check_output_path(stage_path, out)
    stage = open_stage(stage_path)
    scene = load(stage, glue=glue)
    try:
        configure(scene, settings)
        if settings.ground == "auto" and not scene.static_ids:
            add_ground(scene, friction=settings.ground_friction, restitution=settings.ground_restitution)
        shot = None
        if projectile is not None:
            shot = fire_projectile(scene, projectile["target"], projectile["velocity"],
                                   mass=projectile.get("mass", 5.0), radius=projectile.get("radius", 0.1))
        if radial is not None:
            radial_impulse(scene, radial["centre"], radial["impulse"], radial["radius"])
        every = max(1, int(round(settings.hz / fps)))
        frames: list[tuple[int, dict, object]] = []
        paths = [b.path for b in scene.dynamic]

        def record(step):
            poses = {p: scene.prim_pose(p) for p in paths}
            shot_pos = None
            if shot is not None:
                shot_pos = np.asarray(pb.getBasePositionAndOrientation(shot, physicsClientId=scene.client)[0])
            frames.append((step // every, poses, shot_pos))
            if progress is not None:
                progress(step, int(round(seconds * settings.hz)))

        run(scene, seconds, settings, every=every, record=record)
    finally:
        scene.disconnect()
    layer = _baked_layer(stage, stage_path, out, frames, fps, projectile, scene.meters_per_unit)
    save_layer(layer, out)
    return dict(out=out, bodies=len(paths), frames=len(frames), seconds=seconds)


def _baked_layer(stage, stage_path, out, frames, fps, projectile, mpu):
    from pxr import Gf, Sdf, Usd, UsdGeom

    layer = Sdf.Layer.CreateAnonymous(".usda")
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
    layer.endTimeCode = frames[-1][0] if frames else 0
    T = Sdf.ValueTypeNames
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    with Sdf.ChangeBlock():
        for path in frames[0][1] if frames else {}:
            prim = stage.GetPrimAtPath(path)
            parent = prim.GetParent()
            to_parent = np.linalg.inv(np.array(cache.GetLocalToWorldTransform(parent))) \
                if parent and not parent.IsPseudoRoot() else np.eye(4)
            local = np.array(cache.GetLocalToWorldTransform(prim)) @ to_parent
            scale = np.linalg.norm(local[:3, :3], axis=1)
            spec = Sdf.CreatePrimInLayer(layer, path)
            spec.specifier = Sdf.SpecifierOver
            t = Sdf.AttributeSpec(spec, "xformOp:translate:sim", T.Double3)
            o = Sdf.AttributeSpec(spec, "xformOp:orient:sim", T.Quatf)
            s = Sdf.AttributeSpec(spec, "xformOp:scale:sim", T.Float3)
            s.default = Gf.Vec3f(*map(float, scale))
            order = Sdf.AttributeSpec(spec, "xformOpOrder", T.TokenArray, Sdf.VariabilityUniform)
            order.default = ["xformOp:translate:sim", "xformOp:orient:sim", "xformOp:scale:sim"]
            for frame, poses, _ in frames:
                pos, q = poses[path]
                world = np.eye(4)
                world[:3, :3] = _quat_matrix_rows(q)
                world[3, :3] = pos
                loc = world @ to_parent
                rot = loc[:3, :3] / np.linalg.norm(loc[:3, :3], axis=1)[:, None]
                qw = _matrix_quat(rot)
                layer.SetTimeSample(t.path, frame, Gf.Vec3d(*map(float, loc[3, :3])))
                layer.SetTimeSample(o.path, frame, Gf.Quatf(*map(float, qw)))
        if projectile is not None and frames:
            base = Sdf.Path(f"/{layer.defaultPrim}" if layer.defaultPrim else "/")
            spec = Sdf.CreatePrimInLayer(layer, base.AppendChild("Projectile"))
            spec.specifier, spec.typeName = Sdf.SpecifierDef, "Sphere"
            r = Sdf.AttributeSpec(spec, "radius", T.Double)
            r.default = float(projectile.get("radius", 0.1)) / mpu
            t = Sdf.AttributeSpec(spec, "xformOp:translate", T.Double3)
            order = Sdf.AttributeSpec(spec, "xformOpOrder", T.TokenArray, Sdf.VariabilityUniform)
            order.default = ["xformOp:translate"]
            for frame, _, shot in frames:
                layer.SetTimeSample(t.path, frame, Gf.Vec3d(*map(float, shot / mpu)))
    return layer


def _quat_matrix_rows(q_wxyz) -> np.ndarray:
    """(3, 3) row-vector rotation matrix (USD convention: points @ m) of a wxyz quaternion."""
    from scipy.spatial.transform import Rotation

    w, x, y, z = q_wxyz
    return Rotation.from_quat([x, y, z, w]).as_matrix().T


def _matrix_quat(rows: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(rows.T).as_quat()
    return np.array([w, x, y, z]) if w >= 0 else -np.array([w, x, y, z])
