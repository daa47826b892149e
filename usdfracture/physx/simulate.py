"""``usdfracture simulate --engine physx``: the stage run in PhysX and baked as ``bullet.simulate.bake``
bakes it (the same layer: per body ``xformOp:*:sim`` time samples, the projectile as a Sphere)."""
from __future__ import annotations

import math

import numpy as np

from ..bullet.simulate import Settings, baked_layer, sample_rate
from ..errors import InputError
from .scene import PhysxScene, open_stage
from .setup import Projectile, Setup


def impact_setup(run: PhysxScene, ground, projectile=None, radial=None, iterations=None,
                 velocity_iterations=None) -> Setup:
    """The ``Setup`` of a hit on ``run``'s asset (before it opens): ``ground`` height (m) or None;
    projectile: dict(target=(3,) m, velocity=(3,) m/s, mass=kg, radius=m), the sphere starting where
    it clears the asset's bounds on the line to the target (``bullet.simulate.fire_projectile``
    starts it a shard's size away: the same hit); radial: dict(centre=(3,) m, impulse=N s,
    radius=m), every body's velocity changed by an impulse away from the centre falling off
    linearly to 0 at the radius (as ``bullet.simulate.radial_impulse``); iterations,
    velocity_iterations: PhysX's solver iterations (``Setup``), None to keep the stage's."""
    shot = velocities = None
    if projectile is not None:
        target = np.asarray(projectile["target"], float)
        velocity = np.asarray(projectile["velocity"], float)
        mass, radius = float(projectile.get("mass", 5.0)), float(projectile.get("radius", 0.1))
        if not (np.all(np.isfinite(target)) and np.all(np.isfinite(velocity))):
            raise InputError(f"the projectile's target and velocity must be finite numbers, got {target.tolist()}, "
                             f"{velocity.tolist()}")
        if not (math.isfinite(mass) and mass > 0 and math.isfinite(radius) and radius > 0):
            raise InputError(f"the projectile needs a positive mass and radius (got {mass} kg, {radius} m)")
        speed = float(np.linalg.norm(velocity))
        if speed == 0:
            raise InputError("the projectile needs a non-zero velocity")
        start = target - velocity / speed * exit_distance(target, -velocity / speed, run.bounds, radius)
        shot = Projectile(tuple(start.tolist()), tuple(velocity.tolist()), mass, radius)
    if radial is not None:
        velocities = radial_velocities(run, radial["centre"], radial["impulse"], radial["radius"])
    return Setup(ground=ground, projectile=shot, velocities=velocities or {}, position_iterations=iterations,
                 velocity_iterations=velocity_iterations)


def exit_distance(point, direction, bounds, radius) -> float:
    """How far (m) from ``point`` along unit ``direction`` (3,) a sphere of ``radius`` clears the box
    ``bounds`` (2, 3) m, plus one radius of room (at least one radius)."""
    lo, hi = bounds[0] - radius, bounds[1] + radius
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.stack([(lo - point) / direction, (hi - point) / direction])
    far = np.where(np.abs(direction) > 1e-12, t.max(axis=0), np.inf)
    return max(float(far.min()), 0.0) + radius


def radial_velocities(run: PhysxScene, centre, impulse: float, radius: float) -> dict:
    """{body path: (velocity (3,) m/s, angular (3,) rad/s)}: each body of ``run`` pushed away from
    ``centre`` (m) by ``impulse`` N s at the centre falling off linearly to 0 at ``radius`` m, at its
    centre of mass (computed from the stage's mass as PhysX will hold it: read from a probe run)."""
    centre = np.asarray(centre, float)
    if not (np.all(np.isfinite(centre)) and math.isfinite(impulse) and math.isfinite(radius) and radius > 0):
        raise InputError(f"a radial impulse needs a finite centre and impulse and a positive radius "
                         f"(got {centre.tolist()}, {impulse} N s, {radius} m)")
    with PhysxScene(run.stage_path, Setup(gravity=(0.0, 0.0, 0.0)), hz=run.hz, stage=run.stage) as probe:
        com, mass = probe.com0, probe.mass
    out = {}
    for path, p, m in zip(run.paths, com, mass):
        d = p - centre
        dist = float(np.linalg.norm(d))
        if 0 < dist < radius:
            out[path] = (d / dist * impulse * (1.0 - dist / radius) / m, np.zeros(3))
    return out


def bake(stage_path: str, out: str, *, seconds: float = 3.0, fps: float | None = None, settings: Settings | None = None,
         projectile=None, radial=None, progress=None) -> dict:
    """Simulate ``stage_path`` in PhysX and write the motion to ``out`` (``bullet.simulate.bake``'s
    arguments and layer; ``settings.iterations`` is PhysX's position iterations, at most 255, and
    substeps are not offered: PhysX steps at ``hz``)."""
    from ..usd.author import check_output_path
    from ..usd.save import save_layer

    settings = (settings or Settings(iterations=16)).check(seconds)
    if settings.substeps != 1:
        raise InputError("--substeps is not offered with --engine physx; raise --hz instead")
    if settings.iterations > 255:
        raise InputError(f"--iterations is at most 255 with --engine physx, got {settings.iterations}")
    fps = sample_rate(fps, settings.hz)
    check_output_path(stage_path, out)
    stage = open_stage(stage_path)
    probe = PhysxScene(stage_path, hz=settings.hz, stage=stage)
    has_static = _has_static_collider(stage)
    ground = probe.lowest if settings.ground == "auto" and not has_static else None
    setup = impact_setup(probe, ground, projectile, radial, settings.iterations)
    every = max(1, int(round(settings.hz / fps)))
    total = int(round(seconds * settings.hz))
    frames, positions, quats, shots = [], [], [], []
    with PhysxScene(stage_path, setup, hz=settings.hz, stage=stage) as run:
        state, done = run.start, 0
        while True:
            frames.append(done // every)
            positions.append(state.positions / run.mpu)
            quats.append(state.orientations)
            if setup.projectile is not None:
                shots.append(run.projectile_position())
            if progress is not None:
                progress(done, total)
            if done >= total:
                break
            state = run.step(min(every, total - done))
            done += min(every, total - done)
        mpu, paths, broken, pieces = run.mpu, run.paths, run.broken(), run.pieces()
    shot = None if setup.projectile is None else dict(radius=setup.projectile.radius)
    layer = baked_layer(stage, stage_path, out, paths, frames, np.stack(positions, axis=1), np.stack(quats, axis=1),
                         np.array(shots) / mpu if shots else None, shot, mpu, fps)
    save_layer(layer, out, self_contained=out.lower().endswith(".usdz"))
    return dict(out=out, bodies=len(paths), frames=len(frames), seconds=seconds, engine="physx",
                bonds_broken=broken, pieces=pieces)


def _has_static_collider(stage) -> bool:
    """An enabled collider that is not part of an enabled rigid body (a ground the stage brings)."""
    from pxr import UsdPhysics

    for prim in stage.Traverse():
        if prim.HasAPI(UsdPhysics.CollisionAPI) and UsdPhysics.CollisionAPI(prim).GetCollisionEnabledAttr().Get() is not False:
            p = prim
            while p and not p.IsPseudoRoot() and not p.HasAPI(UsdPhysics.RigidBodyAPI):
                p = p.GetParent()
            if not p or p.IsPseudoRoot():
                return True
            body = UsdPhysics.RigidBodyAPI(p)
            if body.GetRigidBodyEnabledAttr().Get() is False:
                return True
    return False
