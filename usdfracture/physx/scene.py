"""A stage running in PhysX with a ``Setup`` over it: the asset's dynamic bodies, their mass
properties as PhysX holds them, their state each step, and the joints counted broken.

    with PhysxScene("asset.usdc", Setup(ground=0.0)) as run:
        run.step(240)
        run.drift(), run.broken(), run.pieces()
"""
from __future__ import annotations

import os
import shutil
import tempfile

import numpy as np

from ..geometry import rotations
from ..errors import InputError
from .joints import BreakWatch, joint_frames
from .runtime import BodyState, Session
from .setup import PROJECTILE, Setup, stage_units, write_setup


def open_stage(stage_path: str):
    """The stage at ``stage_path`` (usd-core; ``InputError`` when it cannot be read)."""
    from ..usd.source import open_usd

    return open_usd(os.fspath(stage_path))


def dynamic_bodies(stage) -> list:
    """Sorted prim paths of the stage's enabled, non-kinematic rigid bodies (OpenUSD's parser)."""
    from ..bullet.parse import parse_stage

    return sorted(str(p) for p, d in parse_stage(stage).get("RigidBody", [])
                  if getattr(d, "rigidBodyEnabled", True) and not d.kinematicBody)


def world_points(stage, paths: list) -> np.ndarray:
    """(m, 3) stage units: every point of the Mesh prims at and under ``paths`` in the world, and
    the corners of the world bounds of other geometry there."""
    from pxr import Usd, UsdGeom

    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    bboxes = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_, UsdGeom.Tokens.proxy])
    out = []
    for path in paths:
        for prim in Usd.PrimRange(stage.GetPrimAtPath(path)):
            if prim.IsA(UsdGeom.Mesh):
                pts = prim.GetAttribute("points").Get()
                if pts:
                    m = np.array(cache.GetLocalToWorldTransform(prim))
                    p = np.asarray(pts, np.float64)
                    out.append(p @ m[:3, :3] + m[3, :3])
            elif prim.IsA(UsdGeom.Gprim):
                r = bboxes.ComputeWorldBound(prim).ComputeAlignedRange()
                if not r.IsEmpty():
                    lo, hi = np.array(r.GetMin()), np.array(r.GetMax())
                    out.append(np.array([lo, hi]))
    return np.concatenate(out) if out else np.zeros((0, 3))


class PhysxScene:
    """The stage at ``stage_path`` (``stage``: it opened with usd-core, if the caller has it) with
    ``setup`` (default: nothing added) in PhysX, stepped at ``hz``; a context manager (the run's layer
    lives in a temporary folder removed on exit). Constructing it reads the stage only; the bodies,
    their bounds and joints are known before PhysX opens."""

    def __init__(self, stage_path: str, setup: Setup | None = None, *, hz: float = 240.0, stage=None):
        self.stage_path = os.fspath(stage_path)
        self.stage = stage if stage is not None else open_stage(self.stage_path)
        self.setup, self.hz = setup or Setup(), float(hz)
        self.mpu, self.kpu, self.up = stage_units(self.stage)
        self.paths = dynamic_bodies(self.stage)
        if not self.paths:
            raise InputError(f"{self.stage_path}: no dynamic rigid body (UsdPhysics RigidBodyAPI) to simulate")
        pts = world_points(self.stage, self.paths) * self.mpu
        if not len(pts):
            raise InputError(f"{self.stage_path}: the rigid bodies have no geometry to measure")
        self.bounds = np.array([pts.min(0), pts.max(0)])  #: (2, 3) m at the start
        self.size = float(np.max(self.bounds[1] - self.bounds[0]))  #: the asset's largest side, m
        self.frames = joint_frames(self.stage, self.paths, self.mpu)
        self.watch = BreakWatch(self.frames, self.size)
        self._tmp = self._session = None

    @property
    def lowest(self) -> float:
        """The asset's lowest point along the up axis at the start (m)."""
        return float(self.bounds[0]["XYZ".index(self.up)])

    def __enter__(self) -> "PhysxScene":
        self._tmp = tempfile.mkdtemp(prefix="usdfracture-physx-")
        try:
            layer = write_setup(self.stage, self.stage_path, self.setup, os.path.join(self._tmp, "run.usda"),
                                self.paths)
            self._session = Session(layer, mpu=self.mpu, kpu=self.kpu).__enter__()
            held = self._session.body_mass()
            missing = [p for p in self.paths if p not in held]
            if missing:
                raise InputError(f"{self.stage_path}: PhysX made no rigid body of {len(missing)} of them, "
                                 f"e.g. {missing[0]} (a collider it cannot build?)")
            self.mass = np.array([held[p][0] for p in self.paths])  #: (n,) kg, as PhysX holds them
            self.com_local = np.array([held[p][1] for p in self.paths]).reshape(-1, 3)  #: (n, 3) m, body frames
            self.inertia = self._inertia()  #: (n, 3, 3) kg m^2 about the centre of mass, body frames
            self.start = self.state()
            self.com0 = self.start.com(self.com_local)
            self.watch.update(self.start.positions, self.start.orientations)
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc) -> None:
        try:
            if self._session is not None:
                self._session.close()
                self._session = None
        finally:
            if self._tmp is not None:
                shutil.rmtree(self._tmp, ignore_errors=True)
                self._tmp = None

    def _inertia(self) -> np.ndarray:
        got = self._session.read("RIGID_BODY", ["inertia", "centerOfMassOrientation"])
        moments = np.array([got["inertia"][p] for p in self.paths], np.float64).reshape(-1, 3, 3)
        frame = rotations.matrix(rotations.from_xyzw(
            np.array([got["centerOfMassOrientation"][p] for p in self.paths], np.float64).reshape(-1, 4)))
        tensor = frame @ moments @ np.swapaxes(frame, 1, 2)
        return tensor * self.kpu * self.mpu ** 2

    def joint_count(self) -> int:
        return self._session.joint_count()

    def step(self, count: int = 1) -> BodyState:
        """``count`` steps; then the state, with the joints' breaks counted on it."""
        self._session.step(1.0 / self.hz, count)
        s = self.state()
        self.watch.update(s.positions, s.orientations)
        return s

    @property
    def time(self) -> float:
        return self._session.time

    def state(self) -> BodyState:
        return self._session.bodies(self.paths)

    def projectile_position(self) -> np.ndarray:
        """(3,) m: where the projectile is."""
        return self._session.bodies([PROJECTILE]).positions[0]

    def broken(self) -> int:
        return int(self.watch.broken.sum())

    def pieces(self) -> int:
        return self.watch.pieces()

    def drift(self, state: BodyState) -> float:
        """Largest centre-of-mass displacement since the start (m)."""
        return float(np.linalg.norm(state.com(self.com_local) - self.com0, axis=1).max())

    def energy(self, state: BodyState, gravity: np.ndarray) -> float:
        """Kinetic plus potential energy (J) of the asset's bodies, potential along -``gravity`` (3,) m/s^2."""
        r = rotations.matrix(state.orientations)
        inertia = r @ self.inertia @ np.swapaxes(r, 1, 2)
        kinetic = 0.5 * self.mass @ np.sum(state.linear ** 2, axis=1) \
            + 0.5 * np.einsum("ni,nij,nj->", state.angular, inertia, state.angular)
        return float(kinetic - self.mass @ (state.com(self.com_local) @ np.asarray(gravity, float)))

    def at_rest(self, state: BodyState, speed: float) -> bool:
        """Every body slower than ``speed`` m/s (and turning slower than that over 2 m)."""
        return bool(np.all(np.linalg.norm(state.linear, axis=1) < speed)
                    and np.all(np.linalg.norm(state.angular, axis=1) * 2.0 < speed))


def run_gravity(stage, setup: Setup) -> np.ndarray:
    """(3,) m/s^2 the run has: the setup's, else the stage's first physics scene's (a magnitude left
    at its fallback, or a direction at (0, 0, 0), is Earth's along -up), else standard gravity along -up."""
    from pxr import UsdPhysics

    from .setup import STANDARD_GRAVITY

    if setup.gravity is not None:
        return np.asarray(setup.gravity, float)
    mpu, _, up = stage_units(stage)
    down = -np.eye(3)["XYZ".index(up)]
    for prim in stage.Traverse():
        if prim.IsA(UsdPhysics.Scene):
            scene = UsdPhysics.Scene(prim)
            d = np.array(scene.GetGravityDirectionAttr().Get() or (0, 0, 0), float)
            m = scene.GetGravityMagnitudeAttr().Get()
            size = float(m) * mpu if m is not None and np.isfinite(m) and m >= 0 else STANDARD_GRAVITY
            return (d / np.linalg.norm(d) if np.linalg.norm(d) > 0 else down) * size
    return down * STANDARD_GRAVITY
