"""UsdPhysics fixed joints as PyBullet constraints that break the way UsdPhysics says (the joint
model, ``load(glue="joints")``; the default is ``cluster.Clusters``, 19x cheaper a step at 1000 shards).

PhysX semantics: a joint breaks when its constraint force exceeds ``breakForce`` or its torque
exceeds ``breakTorque``. PyBullet has no breakable constraint, so ``Glue.step`` reads every live
joint's force and moment after the step (``getConstraintState``, which works only for multibody
bodies: jointed bodies are loaded with ``useMaximalCoordinates=False``), and when some exceed their
limits it removes them, restores the state from before the step and solves the step again: an
impulse that breaks a bond must not spread through a network that is still rigid.

Shards that touch inside one intact piece would fight the joints holding them (they are not
exactly flush once the margin is applied), so collisions are filtered between every pair of
touching bodies of a piece, and enabled again when the piece splits and they end up apart.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .quiet import pybullet

MAX_RESOLVES = 8  #: at most this many re-solves of one step (each removes the bonds that broke)
CONVERGE_FACTOR = 4  #: an overloading step is checked again with this many times the iterations
UNBREAKABLE_FORCE = 1e12  #: PyBullet's cap on a joint's force (N); its default is only 500 N


@dataclass
class Joint:
    """One fixed joint as loaded: prim path, constraint id, the two bodies, break limits (SI)."""

    path: str
    constraint: int
    body0: int
    body1: int
    break_force: float  # N, inf when unbreakable
    break_torque: float  # N m, inf when unbreakable
    collide: bool = False  # the joint's collisionEnabled
    broken: bool = False


@dataclass
class Glue:
    """The fixed joints of a scene, the intact pieces they hold together, and the collision
    filtering inside each piece."""

    client: int
    joints: list
    bodies: list  # PyBullet ids of every dynamic body
    filtered: set = field(default_factory=set)  # (id, id) pairs whose collision is off
    broken_log: list = field(default_factory=list)  # (step, joint path) in the order they broke
    steps: int = 0

    @property
    def live(self) -> list:
        return [j for j in self.joints if not j.broken]

    @property
    def breakable(self) -> bool:
        return any(math.isfinite(j.break_force) or math.isfinite(j.break_torque) for j in self.live)

    def pieces(self) -> list:
        """The intact pieces: sets of body ids held together by live joints (every body once)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        index = {b: i for i, b in enumerate(self.bodies)}
        live = [(index[j.body0], index[j.body1]) for j in self.live if j.body0 in index and j.body1 in index]
        n = len(self.bodies)
        if not live:
            return [{b} for b in self.bodies]
        a, b = np.array(live).T
        graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
        count, label = connected_components(graph, directed=False)
        out = [set() for _ in range(count)]
        for body, lab in zip(self.bodies, label):
            out[lab].add(body)
        return out

    def describe(self) -> str:
        return f"fixed joints; {len(self.filtered)} touching pairs inside pieces do not collide (joint model)"

    def filter_touching(self, bounds: dict, margin: float) -> None:
        """Turn collisions off between touching bodies of the same piece (and between the two
        bodies of every joint that says collisionEnabled = false)."""
        pb = pybullet()
        for j in self.live:
            if not j.collide:
                self._set(j.body0, j.body1, False)
        for piece in self.pieces():
            ids = sorted(piece)
            if len(ids) < 2:
                continue
            lo = np.array([bounds[i][0] for i in ids]) - 2 * margin
            hi = np.array([bounds[i][1] for i in ids]) + 2 * margin
            for k, a in enumerate(ids):
                near = np.flatnonzero(np.all((lo[k + 1:] <= hi[k]) & (hi[k + 1:] >= lo[k]), axis=1)) + k + 1
                for m in near:
                    b = ids[m]
                    if pb.getClosestPoints(a, b, 2 * margin, physicsClientId=self.client):
                        self._set(a, b, False)

    def _set(self, a: int, b: int, enable: bool) -> None:
        pb = pybullet()
        key = (min(a, b), max(a, b))
        if enable and key in self.filtered:
            self.filtered.discard(key)
        elif not enable and key not in self.filtered:
            self.filtered.add(key)
        else:
            return
        pb.setCollisionFilterPair(a, b, -1, -1, int(enable), physicsClientId=self.client)

    def _refilter(self) -> None:
        """After bonds broke: bodies that now belong to different pieces collide again."""
        label = {}
        for k, piece in enumerate(self.pieces()):
            for b in piece:
                label[b] = k
        joined = {(min(j.body0, j.body1), max(j.body0, j.body1)) for j in self.live if not j.collide}
        for a, b in list(self.filtered):
            if label.get(a) != label.get(b) and (a, b) not in joined:
                self._set(a, b, True)

    def over_limit(self) -> list:
        """Live breakable joints whose force or torque in the last step exceeded their limits."""
        pb = pybullet()
        out = []
        for j in self.live:
            if not (math.isfinite(j.break_force) or math.isfinite(j.break_torque)):
                continue
            s = pb.getConstraintState(j.constraint, physicsClientId=self.client)
            force = math.sqrt(s[0] ** 2 + s[1] ** 2 + s[2] ** 2)
            torque = math.sqrt(s[3] ** 2 + s[4] ** 2 + s[5] ** 2)
            if force > j.break_force or torque > j.break_torque:
                out.append(j)
        return out

    def step(self) -> list:
        """One simulation step with breaking; returns the joints that broke in it.

        A step that overloads joints is solved again with ``CONVERGE_FACTOR`` times the solver
        iterations first: the solver shares loads among redundant joints only roughly when it
        stops early (measured: the first step of a glued cube put up to 1.5x its limit on a bond
        that carries 0.7x at convergence), and a bond must not break on that error."""
        pb = pybullet()
        self.steps += 1
        if not self.breakable:
            pb.stepSimulation(physicsClientId=self.client)
            return []
        state = pb.saveState(physicsClientId=self.client)
        broke = []
        try:
            for _ in range(MAX_RESOLVES):
                pb.stepSimulation(physicsClientId=self.client)
                over = self.over_limit()
                if over:
                    iterations = pb.getPhysicsEngineParameters(physicsClientId=self.client)["numSolverIterations"]
                    pb.restoreState(stateId=state, physicsClientId=self.client)
                    pb.setPhysicsEngineParameter(numSolverIterations=iterations * CONVERGE_FACTOR,
                                                 physicsClientId=self.client)
                    pb.stepSimulation(physicsClientId=self.client)
                    pb.setPhysicsEngineParameter(numSolverIterations=iterations, physicsClientId=self.client)
                    over = self.over_limit()
                if not over:
                    break
                pb.restoreState(stateId=state, physicsClientId=self.client)
                for j in over:
                    pb.removeConstraint(j.constraint, physicsClientId=self.client)
                    j.broken = True
                    self.broken_log.append((self.steps, j.path))
                broke += over
                self._refilter()
            else:  # still breaking after the last re-solve: keep that step
                pb.stepSimulation(physicsClientId=self.client)
        finally:
            pb.removeState(state, physicsClientId=self.client)
        return broke


def jointed_bodies(parsed: dict) -> set:
    """Prim paths of the bodies that enabled fixed joints connect."""
    out = set()
    for _, desc in parsed.get("FixedJoint", []):
        if desc.jointEnabled:
            out.update(p for p in (str(desc.body0), str(desc.body1)) if p)
    return out


def fixed_joints(parsed: dict, bodies: dict, warn) -> list:
    """(path, desc, body0, body1) of every enabled FixedJoint between two different loaded bodies."""
    out, skipped = [], []
    for path, desc in parsed.get("FixedJoint", []):
        if not desc.jointEnabled:
            continue
        b0, b1 = bodies.get(str(desc.body0)), bodies.get(str(desc.body1))
        if b0 is None or b1 is None or b0 is b1:
            skipped.append(path)
            continue
        out.append((path, desc, b0, b1))
    if skipped:
        warn(f"{len(skipped)} fixed joint(s) not between two loaded bodies, skipped: {', '.join(skipped[:5])}")
    return out


def break_limits(desc, mpu: float, kpu: float) -> tuple[float, float]:
    """(force N, torque N m) of a joint's breakForce / breakTorque, from stage units:
    F_N = F_stage * kilogramsPerUnit * metersPerUnit, torque times metersPerUnit once more."""
    return float(desc.breakForce) * kpu * mpu, float(desc.breakTorque) * kpu * mpu * mpu


def base_frame(body, pos, rot, mpu: float):
    """A frame given in a body prim's frame (position in stage units, Gf quaternion) in the body's
    PyBullet base frame (centre of mass, principal axes, metres): (position (3,), xyzw (4,))."""
    from scipy.spatial.transform import Rotation

    principal = Rotation.from_quat(body.principal)
    w, x, y, z = rot.GetReal(), *rot.GetImaginary()
    local = principal.inv().apply(np.array(pos, float) * mpu - body.com_local)
    return local, (principal.inv() * Rotation.from_quat([x, y, z, w])).as_quat()


def load_fixed_joints(parsed: dict, bodies: dict, client: int, mpu: float, kpu: float, warn) -> list:
    """A PyBullet fixed constraint per enabled FixedJoint between two loaded bodies, each side's
    frame expressed in its body's base frame."""
    pb = pybullet()
    joints = []
    for path, desc, b0, b1 in fixed_joints(parsed, bodies, warn):
        p0, q0 = base_frame(b0, desc.localPose0Position, desc.localPose0Orientation, mpu)
        p1, q1 = base_frame(b1, desc.localPose1Position, desc.localPose1Orientation, mpu)
        cid = pb.createConstraint(b0.body_id, -1, b1.body_id, -1, pb.JOINT_FIXED, [0, 0, 0],
                                  p0.tolist(), p1.tolist(), q0.tolist(), q1.tolist(), physicsClientId=client)
        pb.changeConstraint(cid, maxForce=UNBREAKABLE_FORCE, physicsClientId=client)
        force, torque = break_limits(desc, mpu, kpu)
        joints.append(Joint(path, cid, b0.body_id, b1.body_id, force, torque, collide=bool(desc.collisionEnabled)))
    return joints
