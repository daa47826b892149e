"""UsdPhysics fixed joints as PyBullet constraints that break where the bonds' mechanics says (the
joint model, ``load(glue_model="joints")``; the default is ``cluster.ClusterModel``, far cheaper a
step for many shards).

Each fixed joint is a PyBullet fixed constraint between the two bodies' centre-of-mass frames, so
the bodies really move apart a little (the constraint solver is iterative and soft). What breaks a
joint is not the constraint force PyBullet reports: that is the solver's unconverged, position-
corrected impulse, well above the static load on a hanging chain. After every step each piece's
load is read instead (contacts and gravity on its bodies, less the inertia of the rigid motion the
piece took), and the joints carry the loads that balance it, found the same way as in the cluster
model (``stress``: elastic least squares, the combined failure criterion, progressive failure; a resting piece's
contacts balanced to statics, ``statics``). Joints that break are removed, the state restored, and the step
solved again without them (up to ``MAX_RESOLVES`` times).

Shards that touch inside one intact piece would fight the joints holding them (they are not
exactly flush once the margin is applied), so collisions are filtered between every pair of
touching bodies of a piece, and enabled again when the piece splits and they end up apart.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import rotations
from ..geometry.polygons import connected_labels
from ..mechanics.stress import BondNetwork, StressSolver, progressive_failure, utilisation
from .quiet import pybullet
from .shapes import body_pose
from .jointbonds import bonds_from_joints
from .statics import at_rest, balance_to_rest

#: measured (docs/limits.md, Glue): the largest bond load a supported structure reached in the joint model
#: over its static load, 50-200 iterations (a 3 m slab of 20 shards on knife edges sagging)
JOINT_MODEL_STATICS_ERROR = 3.6

MAX_RESOLVES = 8  #: at most this many re-solves of one step (each removes the joints that broke)
UNBREAKABLE_FORCE = 1e12  #: PyBullet's cap on a joint's force (N); its default is only 500 N


@dataclass
class Joint:
    """One fixed joint as loaded: prim path, constraint id, the two loader ``Body`` objects, the
    ``cluster.Bond`` that says what breaks it, and its collisionEnabled."""

    path: str
    constraint: int
    body0: object
    body1: object
    bond: object
    collide: bool = False
    broken: bool = False

    @property
    def breakable(self) -> bool:
        return bool(np.isfinite(self.bond.capacity).any())


@dataclass
class JointModel:
    """The fixed joints of a scene, the intact pieces they hold together, and the collision
    filtering inside each piece. bodies: every loaded ``Body``."""

    client: int
    joints: list
    bodies: list
    filtered: set = field(default_factory=set)  # (id, id) pairs whose collision is off
    broken_log: list = field(default_factory=list)  # (step, joint path) in the order they broke
    steps: int = 0
    _networks: dict = field(default_factory=dict)  # piece key -> (reference body, network, solver, ...)
    _solved: list = field(default_factory=list)  # [(joints, utilisation (k,))] of the last step's solves

    @property
    def live(self) -> list:
        return [j for j in self.joints if not j.broken]

    def pieces(self) -> list:
        """The intact pieces: sets of body ids held together by live joints (every dynamic body once)."""
        dynamic = [b.body_id for b in self.bodies if b.dynamic]
        index = {b: i for i, b in enumerate(dynamic)}
        live = [(index[j.body0.body_id], index[j.body1.body_id]) for j in self.live
                if j.body0.body_id in index and j.body1.body_id in index]
        count, label = connected_labels(len(dynamic), np.array(live, int).reshape(-1, 2))
        out = [set() for _ in range(count)]
        for body, lab in zip(dynamic, label):
            out[lab].add(body)
        return out

    def bond_utilisation(self) -> dict:
        """{joint path: load over capacity (``stress.utilisation``; >= 1 breaks)} of the joints solved
        in the last step."""
        return {j.path: float(u) for joints, util in self._solved for j, u in zip(joints, util)}

    def describe(self) -> str:
        return (f"fixed joints; {len(self.filtered)} touching pairs inside pieces do not collide (joint model: "
                f"its soft constraints sag, so what breaks a supported structure is off statics, up to "
                f"{JOINT_MODEL_STATICS_ERROR:g}x measured; the cluster model holds statics)")

    def filter_touching(self, bounds: dict, margin: float) -> None:
        """Turn collisions off between touching bodies of the same piece (and between the two
        bodies of every joint that says collisionEnabled = false)."""
        pb = pybullet()
        for j in self.live:
            if not j.collide:
                self._set(j.body0.body_id, j.body1.body_id, False)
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
        """After joints broke: bodies that now belong to different pieces collide again."""
        label = {}
        for k, piece in enumerate(self.pieces()):
            for b in piece:
                label[b] = k
        joined = {(min(j.body0.body_id, j.body1.body_id), max(j.body0.body_id, j.body1.body_id))
                  for j in self.live if not j.collide}
        for a, b in list(self.filtered):
            if label.get(a) != label.get(b) and (a, b) not in joined:
                self._set(a, b, True)

    # --- loads ----------------------------------------------------------------------------------

    def _jointed_pieces(self) -> list:
        """Lists of live breakable joints, one per connected group of bodies (static bodies anchor)."""
        live = [j for j in self.live]
        if not live:
            return []
        ids = sorted({b.body_id for j in live for b in (j.body0, j.body1)})
        index = {b: i for i, b in enumerate(ids)}
        _, label = connected_labels(len(ids), np.array([(index[j.body0.body_id], index[j.body1.body_id])
                                                         for j in live], int))
        groups: dict = {}
        for j in live:
            groups.setdefault(int(label[index[j.body0.body_id]]), []).append(j)
        return [g for g in groups.values() if any(j.breakable for j in g)]

    def _network(self, joints: list):
        """(bodies, (masses (n,), inertia tensors (n, 3, 3)), BondNetwork, capacity, isotropic, solver) of a
        group of joints, in the
        base frame of its first body as the bodies stand now (cached while the group is intact:
        jointed bodies move together)."""
        key = tuple(sorted(j.path for j in joints))
        if key in self._networks:
            return self._networks[key]
        bodies = sorted({id(b): b for j in joints for b in (j.body0, j.body1)}.values(), key=lambda b: b.path)
        local = {id(b): k for k, b in enumerate(bodies)}
        ref_pos, ref_rot = body_pose(self.client, bodies[0].body_id)
        poses = [body_pose(self.client, b.body_id) for b in bodies]
        com = np.array([ref_rot.T @ (p - ref_pos) for p, _ in poses])
        rot = np.array([ref_rot.T @ r for _, r in poses])
        inertia = np.einsum("nij,nj,nkj->nik", rot, [b.principal_moments for b in bodies], rot)
        fixed = np.array([not b.dynamic for b in bodies])
        point = np.array([rot[local[id(j.body0)]] @ j.bond.point + com[local[id(j.body0)]] for j in joints])
        frame = np.array([rot[local[id(j.body0)]] @ j.bond.frame for j in joints])
        net = BondNetwork(com, np.array([(local[id(j.body0)], local[id(j.body1)]) for j in joints]), point, frame,
                          np.array([j.bond.stiffness for j in joints]), fixed)
        entry = (bodies, (np.array([b.mass for b in bodies]), inertia), net, np.array([j.bond.capacity for j in joints]),
                 np.array([j.bond.isotropic for j in joints], bool), StressSolver(net))
        self._networks = {k: v for k, v in self._networks.items() if not set(k) & set(key)}
        self._networks[key] = entry
        return entry

    def _contacts(self) -> dict:
        """body id -> (points (q, 3), forces on the body (q, 3), touching body ids (q,)) of the last
        step's contacts on each dynamic body, world frame."""
        pb = pybullet()
        dynamic = {b.body_id for b in self.bodies if b.dynamic}
        out: dict = {}
        for c in pb.getContactPoints(physicsClientId=self.client):
            f_on_a = c[9] * np.asarray(c[7]) + c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])
            for body, other, point, f in ((c[1], c[2], c[5], f_on_a), (c[2], c[1], c[6], -f_on_a)):
                if body in dynamic:
                    entry = out.setdefault(body, ([], [], []))
                    entry[0].append(point)
                    entry[1].append(f)
                    entry[2].append(other)
        return {k: (np.array(p, float), np.array(f, float), np.array(o, int)) for k, (p, f, o) in out.items()}

    def _resting(self, bodies: list, before: dict, touching: dict, weight: np.ndarray, gravity: np.ndarray,
                 dt: float) -> bool:
        """A group of jointed bodies rests on what touches it (``statics.at_rest``): from the motion
        of each of them before the step (``before``) and of every body touching them from outside."""
        if not touching:
            return False
        pb = pybullet()
        ids = {b.body_id for b in bodies}
        mine = [before.get(b.body_id, (np.zeros(3), np.zeros(3))) for b in bodies]
        outside = sorted({int(o) for _, _, others in touching.values() for o in others} - ids)
        others = [pb.getBaseVelocity(o, physicsClientId=self.client) for o in outside]
        return at_rest(mine + others, max(b.half_size for b in bodies),
                       sum(f.sum(axis=0) for _, f, _ in touching.values()), weight, gravity, dt)

    def over_limit(self, before: dict, dt: float, gravity: np.ndarray) -> list:
        """Live joints that break under the loads of the last step (``before``: body id -> (v, w) at
        its start): each piece's contacts and gravity, less the inertia of the rigid motion the
        piece took as a whole (its momentum and angular momentum changes). The bodies' own
        accelerations inside a piece are the soft constraints' vibration, not a load: read one by
        one, a bar suddenly loaded by gravity springs far past its static load (docs/limits.md). A
        free piece resting on its supports carries statics: its contacts balanced to its weight
        (``statics``)."""
        pb = pybullet()
        contacts = self._contacts()
        out = []
        self._solved = []
        for joints in self._jointed_pieces():
            bodies, (mass, inertia), net, capacity, isotropic, solver = self._network(joints)
            ref_pos, ref_rot = body_pose(self.client, bodies[0].body_id)
            touching = {b.body_id: contacts[b.body_id] for b in bodies if b.body_id in contacts}
            local = {k: ((p - ref_pos) @ ref_rot, f @ ref_rot) for k, (p, f, _) in touching.items()}
            g = ref_rot.T @ gravity
            rests = not net.fixed.any() and self._resting(bodies, before, touching, mass.sum() * gravity, gravity, dt)
            if rests:
                keys = list(local)
                points = np.vstack([local[k][0] for k in keys])
                forces, couple = balance_to_rest(points, np.ones(len(points)), np.vstack([local[k][1] for k in keys]),
                                                 mass.sum() * g, np.cross(mass @ net.com, g))
                starts = np.cumsum([0] + [len(local[k][0]) for k in keys])
                local = {k: (points[a:b], forces[a:b]) for k, a, b in zip(keys, starts[:-1], starts[1:])}
            force, moment = mass[:, None] * g, np.zeros((len(bodies), 3))
            if rests:  # what the reported points cannot carry, on the body that bears the most
                bears = [np.linalg.norm(local[b.body_id][1], axis=1).sum() if b.body_id in local else 0.0
                         for b in bodies]
                moment[int(np.argmax(bears))] += couple
            dv, dw = np.zeros((len(bodies), 3)), np.zeros((len(bodies), 3))
            for k, b in enumerate(bodies):
                if b.body_id in local:
                    p, f = local[b.body_id]
                    force[k] += f.sum(axis=0)
                    moment[k] += np.cross(p - net.com[k], f).sum(axis=0)
                if b.dynamic:
                    v, w = (np.asarray(x) for x in pb.getBaseVelocity(b.body_id, physicsClientId=self.client))
                    v0, w0 = before[b.body_id]
                    dv[k], dw[k] = ref_rot.T @ (v - v0), ref_rot.T @ (w - w0)
            if not net.fixed.any() and not rests:  # a free piece: the inertia of its rigid motion
                a, alpha = rigid_motion(net.com, mass, inertia, dv / dt, dw / dt)
                force -= mass[:, None] * (a + np.cross(alpha, net.com))
                moment -= inertia @ alpha
            failure = progressive_failure(net, capacity, isotropic, force, moment, solver=solver)
            self._solved.append((joints, utilisation(failure.loads, capacity, isotropic)))
            out += [joints[k] for k in failure.broken]
        return out

    def step(self) -> list:
        """One simulation step with breaking; returns the joints that broke in it."""
        pb = pybullet()
        self.steps += 1
        if not any(j.breakable for j in self.live):
            pb.stepSimulation(physicsClientId=self.client)
            return []
        params = pb.getPhysicsEngineParameters(physicsClientId=self.client)
        dt = params["fixedTimeStep"]
        gravity = np.array([params[f"gravityAcceleration{axis}"] for axis in "XYZ"])
        before = {b.body_id: tuple(np.asarray(x) for x in pb.getBaseVelocity(b.body_id, physicsClientId=self.client))
                  for b in self.bodies if b.dynamic}
        state = pb.saveState(physicsClientId=self.client)
        broke = []
        try:
            for _ in range(MAX_RESOLVES):
                pb.stepSimulation(physicsClientId=self.client)
                over = self.over_limit(before, dt, gravity)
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


def base_frame(body, pos, rot, mpu: float):
    """A frame given in a body prim's frame (position in stage units, Gf quaternion) in the body's
    PyBullet base frame (centre of mass, principal axes, metres): (position (3,), rotation (3, 3))."""
    principal = rotations.matrix(body.principal)
    local = principal.T @ (np.array(pos, float) * mpu - body.com_local)
    return local, principal.T @ rotations.matrix(rotations.from_gf(rot))


def load_fixed_joints(stage, parsed: dict, bodies: dict, client: int, mpu: float, kpu: float, warn) -> list:
    """A PyBullet fixed constraint per enabled FixedJoint between two loaded bodies, each side's
    frame expressed in its body's base frame, with the ``cluster.Bond`` that says what breaks it."""
    pb = pybullet()
    found = fixed_joints(parsed, bodies, warn)
    order = sorted({id(b): b for _, _, b0, b1 in found for b in (b0, b1)}.values(), key=lambda b: b.path)
    bonds = bonds_from_joints(stage, found, order, mpu, kpu)
    joints = []
    for (path, desc, b0, b1), bond in zip(found, bonds):
        p0, r0 = base_frame(b0, desc.localPose0Position, desc.localPose0Orientation, mpu)
        p1, r1 = base_frame(b1, desc.localPose1Position, desc.localPose1Orientation, mpu)
        q0, q1 = (rotations.to_xyzw(rotations.quaternion(r)).tolist() for r in (r0, r1))
        cid = pb.createConstraint(b0.body_id, -1, b1.body_id, -1, pb.JOINT_FIXED, [0, 0, 0],
                                  p0.tolist(), p1.tolist(), q0, q1, physicsClientId=client)
        pb.changeConstraint(cid, maxForce=UNBREAKABLE_FORCE, physicsClientId=client)
        joints.append(Joint(path, cid, b0, b1, bond, collide=bool(desc.collisionEnabled)))
    return joints


def rigid_motion(com, mass, inertia, acceleration, angular):
    """(acceleration of the frame's origin (3,), angular acceleration (3,)) of the rigid motion with
    the same rate of change of momentum and angular momentum as bodies (centres (n, 3), masses (n,),
    inertia tensors (n, 3, 3)) that accelerate at (n, 3) and turn faster at (n, 3) each."""
    total = mass.sum()
    c = mass @ com / total
    d = com - c
    a_c = mass @ acceleration / total
    spin = np.einsum("nij,nj->i", inertia, angular) + np.cross(d, mass[:, None] * acceleration).sum(0)
    inertia_c = inertia.sum(0) + np.einsum("n,nij->ij", mass, (d * d).sum(1)[:, None, None] * np.eye(3)
                                           - d[:, :, None] * d[:, None, :])
    alpha = np.linalg.lstsq(inertia_c, spin, rcond=None)[0]
    return a_c - np.cross(alpha, c), alpha
