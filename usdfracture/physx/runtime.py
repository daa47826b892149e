"""One NVIDIA PhysX session on the CPU (``ovphysx`` + ``ovstage``, ``pip install 'usdfracture[physx]'``):
open a USD layer, step it, read the rigid bodies back.

    with Session("scene.usda") as s:
        s.step(1 / 240, 240)
        state = s.bodies()

ovphysx reads the layer itself (its own USD reader: no usd-core objects cross over), so what PhysX
simulates is the file as written. Everything it returns is in stage units; ``Session`` converts to
metres with the stage's ``metersPerUnit`` (given by the caller, who read the stage with usd-core).
ovphysx and warp are imported here only, the first time a session opens.
"""
from __future__ import annotations

import contextlib
import os
import sys
import warnings
from dataclasses import dataclass

import numpy as np

from ..geometry import rotations

_modules = None


@contextlib.contextmanager
def _output_silenced():
    """File descriptors 1 and 2 sent to /dev/null (PhysX's and Warp's C code print banners and the
    CPU broadphase fallback on stdout, where ``--json`` writes, and stderr, where the command line
    promises one line per error; failures still raise)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


def modules():
    """(ovphysx, ovstage, SimObjectType, ObjectScope), imported once in CPU mode with the PhysX
    schemas registered. ``ModuleNotFoundError`` (name ``ovphysx``, ``ovstage``, ``warp`` or
    ``physx_usd_schemas``) when the extra is missing."""
    global _modules
    if _modules is None:
        os.environ.setdefault("OVPHYSX_DISABLE_GPU", "1")
        with _output_silenced(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import ovphysx
            import ovstage
            import warp

            warp.config.quiet = True
            from ovphysx.samples.python_samples.schema_support import physx_schema_paths
            from ovphysx.types import ObjectScope, SimObjectType

            ovphysx.PhysX.set_cpu_mode(True)
            try:
                paths = physx_schema_paths()
            except FileNotFoundError as e:  # ovphysx does not depend on the package it reads them from
                raise ModuleNotFoundError("the PhysX schemas (physx-usd-schemas) are not installed",
                                          name="physx_usd_schemas") from e
            ovstage.population.register_usd_schemas([str(p) for p in paths])
        _modules = (ovphysx, ovstage, SimObjectType, ObjectScope)
    return _modules


@dataclass(frozen=True)
class BodyState:
    """The dynamic rigid bodies at one instant, rows in ``paths`` order.

    positions (n, 3) m: each body's frame (its prim's world transform, without scale) in the world;
    orientations (n, 4): that frame's rotation, quaternion w, x, y, z;
    linear (n, 3) m/s: velocity of the centre of mass; angular (n, 3) rad/s, world frame.
    """

    paths: tuple
    positions: np.ndarray
    orientations: np.ndarray
    linear: np.ndarray
    angular: np.ndarray

    def com(self, com_local: np.ndarray) -> np.ndarray:
        """(n, 3) centres of mass in the world (m), given them in each body's frame (n, 3) m."""
        return self.positions + np.einsum("nij,nj->ni", rotations.matrix(self.orientations), com_local)


class Session:
    """PhysX simulating the layer at ``path`` (metres per stage unit ``mpu``); a context manager,
    torn down (PhysX, then its ovstage stage) on exit whatever happened."""

    def __init__(self, path: str, *, mpu: float = 1.0, kpu: float = 1.0):
        self.path, self.mpu, self.kpu = os.fspath(path), float(mpu), float(kpu)
        self._physx = self._stage = None
        self.time = 0.0  #: simulated seconds so far

    def __enter__(self) -> "Session":
        ovphysx, ovstage, _, _ = modules()
        try:
            with _output_silenced():
                self._physx = ovphysx.PhysX()
                self._stage = ovstage.Stage("usdfracture")
                ovstage.population.open_usd(self._stage, self.path, ordinal=1, domains=ovstage.PopulationDomain.ALL)
                self._stage.advance_write_floor(ordinal=1).wait()
                self._physx.wait_task(self._physx.attach_ovstage(self._stage, read_ordinal=1))
                # the CPU broadphase notice and Warp's banner come with the first read (not
                # PhysX.warmup(): after it every joint of a glued 50-shard cube came apart at once)
                self.read("RIGID_BODY", ["mass"])
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        physx, stage = self._physx, self._stage
        self._physx = self._stage = None
        try:
            if physx is not None:
                physx.wait_all()
                if physx.is_stage_attached():
                    physx.wait_task(physx.detach_ovstage())
                physx.destroy()
        finally:
            if stage is not None:
                stage.destroy()

    def step(self, dt: float, count: int = 1) -> None:
        """``count`` steps of ``dt`` seconds."""
        for _ in range(count):
            self._physx.step_sync(dt)
        self.time += dt * count

    def read(self, kind: str, attributes: list) -> dict:
        """{attribute: {prim path: value row (numpy)}} of every object of ``kind`` (an ovphysx
        ``SimObjectType`` name: ``RIGID_BODY``, ``JOINT``), fixed-width attributes only."""
        _, _, SimObjectType, ObjectScope = modules()
        out = {a: {} for a in attributes}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # Warp's CUDA notice in CPU mode
            with self._physx.read_sync(getattr(SimObjectType, kind), attributes, scope=ObjectScope.ALL) as result:
                names = result.dictionary
                for group in result.groups:
                    if group.is_delete or group.is_array or not group.tensors:
                        continue
                    name = names.token_to_string(group.attribute)
                    paths = names.get_path_strings(group.prim_list)
                    values = group.tensors[0].numpy().copy()
                    index = group.prim_index_map.numpy() if group.prim_index_map is not None \
                        else np.arange(group.prim_count)
                    for k, row in enumerate(index):
                        out[name][paths[int(row)]] = values[k]
                    del values, group
        return out

    def bodies(self, paths=None) -> BodyState:
        """The rigid bodies' poses and velocities (SI), in ``paths`` order (default: sorted paths)."""
        got = self.read("RIGID_BODY", ["position", "orientation", "linearVelocity", "angularVelocity"])
        paths = tuple(sorted(got["position"])) if paths is None else tuple(paths)
        pos = np.array([got["position"][p] for p in paths], np.float64).reshape(-1, 3) * self.mpu
        quat = rotations.from_xyzw(np.array([got["orientation"][p] for p in paths], np.float64).reshape(-1, 4))
        lin = np.array([got["linearVelocity"][p] for p in paths], np.float64).reshape(-1, 3) * self.mpu
        ang = np.array([got["angularVelocity"][p] for p in paths], np.float64).reshape(-1, 3)
        return BodyState(paths, pos, quat, lin, ang)

    def body_mass(self) -> dict:
        """{body path: (mass kg, centre of mass in the body's frame (3,) m)} as PhysX holds them."""
        got = self.read("RIGID_BODY", ["mass", "centerOfMassPosition"])
        return {p: (float(np.ravel(m)[0]) * self.kpu, np.asarray(got["centerOfMassPosition"][p], np.float64) * self.mpu)
                for p, m in got["mass"].items()}

    def joint_count(self) -> int:
        """How many joints PhysX created (``physxPointer`` rows of ``JOINT``)."""
        return len(self.read("JOINT", ["physxPointer"])["physxPointer"])
