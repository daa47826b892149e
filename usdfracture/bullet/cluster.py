"""Glued shards as intact pieces: each piece is one PyBullet compound body, its bonds break from the
loads it carries, and a piece whose bonds break splits into new bodies.

The joint model (``joints.Glue``) solves every bond as a PyBullet constraint each step (264 ms a step
for a 1000-shard cube at rest, measured); here a piece costs what one rigid body costs, plus one
sparse solve of its bond loads when something pushes on it (``usdfracture.stress``). After each step
the loads on every shard of a piece are what touched it (contact forces, attributed to the shard whose
hulls are nearest the contact point), gravity, and its mass times the acceleration the piece took as
a rigid body; the bonds balance them. Bonds over their ``breakForce`` or ``breakTorque`` break, and
the piece splits into its connected parts, which start from the velocity the piece had before the
step: the impulse that broke the bonds did not pass through them (the part still touching gets it
again in the next step, and may break further). Centripetal and gyroscopic loads of a spinning piece
are left out; with substeps the contact forces are the last substep's.

Impulses applied from outside (``apply_impulse``) load the bonds the same way, as a force over one
step, before they change any velocity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .quiet import pybullet

from ..stress import BondNetwork, StressSolver
from .shapes import carried_pose, hull_compound, quat_xyzw, set_ccd

NEAREST_HULLS = 8  #: candidate hulls tried per contact point (nearest by centre)
MAX_RESOLVES = 8  #: at most this many re-solves of one step (each after the pieces that broke split)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for (..., 3) arrays (np.cross costs ~20 us a call in axis handling on small arrays)."""
    a, b = np.broadcast_arrays(a, b)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def spread_contact_forces(points: np.ndarray, forces: np.ndarray, group: np.ndarray) -> np.ndarray:
    """The contact forces (q, 3) N at points (q, 3) m, spread evenly: per group (q,) (a piece and
    one body touching it), the least-squares forces with the same total force and moment.

    How a rigid body's weight is shared among its contact points is the solver's arbitrary choice
    (measured: PyBullet put 11.6 kN, half the weight of a 1000-shard cube, on one bottom shard); a
    rigid piece cannot tell, but its bonds can. The least-squares split is the linear pressure
    distribution: f_k = F / q + (J^-1 M) x r_k, r_k from the group's centroid, J = sum |r|^2 I - r r^T.
    """
    _, label, count = np.unique(group, return_inverse=True, return_counts=True)
    n = len(count)
    total = np.zeros((n, 3))
    np.add.at(total, label, forces)
    centre = np.zeros((n, 3))
    np.add.at(centre, label, points)
    centre /= count[:, None]
    r = points - centre[label]
    moment = np.zeros((n, 3))
    np.add.at(moment, label, cross(r, forces))
    j = np.zeros((n, 3, 3))
    np.add.at(j, label, (r * r).sum(1)[:, None, None] * np.eye(3) - r[:, :, None] * r[:, None, :])
    spin = np.einsum("nij,nj->ni", np.linalg.pinv(j), moment)
    return total[label] / count[label, None] + cross(spin[label], r)


@dataclass
class Bond:
    """One fixed joint as a bond: prim path, the two shards (indices into ``Clusters.shards``), the
    point it acts at in shard a's base frame (m), its break limits (N, N m; inf when unbreakable)."""

    path: str
    a: int
    b: int
    point: np.ndarray
    break_force: float
    break_torque: float
    broken: bool = False


@dataclass
class Piece:
    """One intact piece: the PyBullet body carrying it, its shards and their bonds (indices), and the
    stress solver and contact lookup built for them (None when nothing in it can break)."""

    body_id: int
    members: np.ndarray
    bonds: np.ndarray
    dynamic: bool
    mass: float
    inertia: np.ndarray  # (3,) principal moments, kg m^2
    solver: StressSolver | None = None
    lookup: tuple | None = None  # (KD-tree of hull centres, hull member index (h,), planes (h, p, 4))
    # per shard in the piece frame: centres of mass (n, 3) m, masses (n,) kg, inertia tensors (n, 3, 3)
    shard_com: np.ndarray | None = None
    shard_mass: np.ndarray | None = None
    shard_inertia: np.ndarray | None = None


def _pose(client, body_id):
    """World pose of a PyBullet body's base frame: (position (3,) m, rotation matrix (3, 3))."""
    return carried_pose(client, body_id, None)


@dataclass
class Clusters:
    """The glued bodies of a scene as intact pieces. ``shards`` are the loader's ``Body`` objects
    (their ``body_id`` and ``offset`` follow the piece that carries them)."""

    client: int
    shards: list
    joints: list  # Bond, one per fixed joint
    intact: list = field(default_factory=list)  # Piece, every shard in exactly one
    broken_log: list = field(default_factory=list)  # (step, bond path) in the order they broke
    steps: int = 0

    def __post_init__(self):
        self._index = {id(b): i for i, b in enumerate(self.shards)}
        self._ends = np.array([(j.a, j.b) for j in self.joints], int).reshape(-1, 2)
        for members in self._components(range(len(self.shards))):
            if len(members) == 1:
                self.intact.append(self._single(members[0]))
            else:
                old = sorted({self.shards[i].body_id for i in members})
                self.intact.append(self._merge(members, inherit=True))
                for body_id in old:
                    pybullet().removeBody(body_id, physicsClientId=self.client)

    # --- topology -------------------------------------------------------------------------------

    def _live_bonds(self, members) -> np.ndarray:
        inside = np.zeros(len(self.shards), bool)
        inside[list(members)] = True
        broken = np.array([j.broken for j in self.joints], bool)
        return np.flatnonzero(~broken & inside[self._ends[:, 0]] & inside[self._ends[:, 1]])

    def _components(self, members) -> list:
        """The connected parts (lists of shard indices, each sorted, by their first shard) of
        ``members`` under the live bonds."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        members = np.asarray(sorted(members), int)
        local = {s: k for k, s in enumerate(members)}
        live = self._live_bonds(members)
        a = np.array([local[self.joints[k].a] for k in live], int)
        b = np.array([local[self.joints[k].b] for k in live], int)
        graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(len(members), len(members)))
        _, label = connected_components(graph, directed=False)
        order = {}
        for k, lab in enumerate(label):
            order.setdefault(lab, []).append(int(members[k]))
        return list(order.values())

    def pieces(self) -> list:
        """The intact pieces, each a set of shard prim paths."""
        return [{self.shards[i].path for i in p.members} for p in self.intact]

    def describe(self) -> str:
        multi = sum(len(p.members) > 1 for p in self.intact)
        return f"bonds; {multi} intact piece(s) simulated as compound bodies (cluster model)"

    # --- bodies ---------------------------------------------------------------------------------

    def _single(self, i: int) -> Piece:
        s = self.shards[i]
        s.offset = None
        return Piece(s.body_id, np.array([i]), np.zeros(0, int), s.dynamic, s.mass, s.inertia)

    def _merge(self, members, v0=None, w0=None, centre0=None, inherit=False) -> Piece:
        """A new body for the shards ``members`` at their current poses, moving with the rigid
        velocity field (v0 at centre0, w0) (centre0 None: at rest), or with inherit, with the
        momentum the shards' own bodies have."""
        pb = pybullet()
        shards = [self.shards[i] for i in members]
        poses = [self.shard_pose(s) for s in shards]
        masses = np.array([s.mass for s in shards])
        dynamic = all(s.dynamic for s in shards)
        pos = np.array([p for p, _ in poses])
        weights = masses if masses.sum() > 0 else np.ones(len(shards))
        centre = weights @ pos / weights.sum()
        inertia = np.zeros((3, 3))
        for s, (p, r), m in zip(shards, poses, masses):
            d = p - centre
            inertia += r @ np.diag(s.inertia) @ r.T + m * (d @ d * np.eye(3) - np.outer(d, d))
        moments, axes = np.linalg.eigh(inertia)
        if np.linalg.det(axes) < 0:
            axes[:, 0] = -axes[:, 0]
        if inherit and dynamic:
            v0, w0, centre0 = self._momentum_velocity(shards, poses, masses, centre, inertia)
        hulls = []
        for s, (p, r) in zip(shards, poses):
            s.offset = (axes.T @ (p - centre), axes.T @ r)
            hulls += [h @ s.offset[1].T + s.offset[0] for h in s.hulls]
        if len(shards) == 1 and len(hulls) == 1:
            shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=hulls[0].tolist(), physicsClientId=self.client)
        else:
            shape = hull_compound(pb, hulls, self.client)
        mass = float(masses.sum()) if dynamic else 0.0
        body_id = pb.createMultiBody(baseMass=mass, baseCollisionShapeIndex=shape, basePosition=centre.tolist(),
                                     baseOrientation=quat_xyzw(axes).tolist(), useMaximalCoordinates=len(hulls) == 1,
                                     physicsClientId=self.client)
        pb.changeDynamics(body_id, -1, mass=mass, localInertiaDiagonal=(moments if dynamic else np.zeros(3)).tolist(),
                          lateralFriction=shards[0].friction, restitution=shards[0].restitution, linearDamping=0.0,
                          angularDamping=0.0, collisionMargin=min(s.margin for s in shards),
                          physicsClientId=self.client)
        if dynamic and len(shards) == 1 and len(hulls) == 1:  # a shard on its own: its base frame is the body's
            set_ccd(pb, body_id, shards[0].ccd_radius, self.client)
        if dynamic and centre0 is not None:
            pb.resetBaseVelocity(body_id, (v0 + cross(w0, centre - centre0)).tolist(), list(w0),
                                 physicsClientId=self.client)
        for s in shards:
            s.body_id = body_id
        members = np.asarray(members, int)
        piece = Piece(body_id, members, self._live_bonds(members), dynamic, mass, moments)
        self._prepare(piece)
        return piece

    def _momentum_velocity(self, shards, poses, masses, centre, inertia):
        """(v (3,), w (3,), centre) of the rigid motion with the shards' total linear and angular
        momentum (their bodies' velocities, world frame)."""
        pb = pybullet()
        momentum, angular = np.zeros(3), np.zeros(3)
        for s, (p, r), m in zip(shards, poses, masses):
            v, w = (np.asarray(x) for x in pb.getBaseVelocity(s.body_id, physicsClientId=self.client))
            momentum += m * v
            angular += r @ (s.inertia * (r.T @ w)) + m * cross(p - centre, v)
        return momentum / masses.sum(), np.linalg.solve(inertia, angular), centre

    def shard_pose(self, s):
        """World pose of a shard's base frame: (position (3,) m, rotation matrix (3, 3))."""
        return carried_pose(self.client, s.body_id, s.offset)

    # --- loads ----------------------------------------------------------------------------------

    def _prepare(self, piece: Piece) -> None:
        """Stress solver and contact lookup of a piece with breakable bonds (None otherwise)."""
        from scipy.spatial import ConvexHull, cKDTree

        bonds = [self.joints[k] for k in piece.bonds]
        if not any(math.isfinite(j.break_force) or math.isfinite(j.break_torque) for j in bonds):
            return
        local = {s: k for k, s in enumerate(piece.members)}
        com = np.array([self.shards[i].offset[0] for i in piece.members])
        point = np.array([self.shards[j.a].offset[1] @ j.point + self.shards[j.a].offset[0] for j in bonds])
        force = np.array([j.break_force for j in bonds])
        torque = np.array([j.break_torque for j in bonds])
        finite = np.isfinite(force)
        capacity = np.where(finite, force, force[finite].max() * 1e3 if finite.any() else 1.0)
        both = finite & np.isfinite(torque) & (force > 0)
        size = float(np.ptp(com, axis=0).max()) or 1.0
        lever = np.where(both, torque / np.where(both, force, 1.0), np.median(torque[both] / force[both])
                         if both.any() else 0.1 * size)
        fixed = np.array([not self.shards[i].dynamic for i in piece.members])
        rot = np.array([self.shards[i].offset[1] for i in piece.members])
        piece.shard_com, piece.shard_mass = com, np.array([self.shards[i].mass for i in piece.members])
        piece.shard_inertia = np.einsum("nij,nj,nkj->nik", rot, [self.shards[i].inertia for i in piece.members], rot)
        piece.solver = StressSolver(BondNetwork(com, np.array([[local[j.a], local[j.b]] for j in bonds]), point,
                                                capacity, lever, fixed))
        centres, owner, planes = [], [], []
        for k, i in enumerate(piece.members):
            s = self.shards[i]
            for h in s.hulls:
                world = h @ s.offset[1].T + s.offset[0]
                centres.append(world.mean(0))
                owner.append(k)
                planes.append(ConvexHull(world).equations)
        width = max(len(p) for p in planes)
        padded = np.zeros((len(planes), width, 4))
        padded[:, :, 3] = -np.inf  # a padding plane never is the farthest
        for k, p in enumerate(planes):
            padded[k, :len(p)] = p
        piece.lookup = (cKDTree(np.array(centres)), np.array(owner), padded)

    def _owners(self, piece: Piece, points: np.ndarray) -> np.ndarray:
        """Index (in piece.members) of the shard each point (q, 3, piece frame) lies on: the one whose
        hull is nearest (least signed distance) among the hulls with the nearest centres."""
        tree, owner, planes = piece.lookup
        k = min(NEAREST_HULLS, len(owner))
        _, cand = tree.query(points, k=k)
        cand = np.asarray(cand).reshape(len(points), k)
        p = planes[cand]  # (q, k, width, 4)
        dist = (np.einsum("qkwj,qj->qkw", p[..., :3], points) + p[..., 3]).max(axis=2)
        return owner[cand[np.arange(len(points)), dist.argmin(axis=1)]]

    def _shard_loads(self, piece, points, forces, dv, dw, dt, gravity):
        """Net force (n, 3) and moment (n, 3) on each shard of a piece (piece frame) that its bonds must
        balance: forces (q, 3) at points (q, 3), gravity (3,), minus mass times the rigid
        acceleration (dv, dw over dt)."""
        com, mass = piece.shard_com, piece.shard_mass
        force = mass[:, None] * (gravity - (dv + cross(dw, com)) / dt)
        moment = -(piece.shard_inertia @ dw) / dt
        if len(points):
            who = self._owners(piece, points)
            np.add.at(force, who, forces)
            np.add.at(moment, who, cross(points - com[who], forces))
        return force, moment

    def _overloaded(self, piece, force, moment) -> list:
        bonds = [self.joints[k] for k in piece.bonds]
        over = piece.solver.over_limit(force, moment, np.array([j.break_force for j in bonds]),
                                       np.array([j.break_torque for j in bonds]))
        return [int(piece.bonds[k]) for k in over]

    # --- stepping -------------------------------------------------------------------------------

    def _watched(self) -> list:
        return [p for p in self.intact if p.solver is not None]

    def _contacts(self, watched) -> dict:
        """The last step's contacts on each watched piece: body id -> (points (q, 3), forces on the
        piece (q, 3)), world frame, spread evenly per touching body. One query for the world."""
        pb = pybullet()
        contacts = pb.getContactPoints(physicsClientId=self.client)
        if not contacts:
            return {}
        ids = np.array([(c[1], c[2]) for c in contacts])
        data = np.array([c[5] + c[6] + c[7] + (c[9], c[10]) + c[11] + (c[12],) + c[13] for c in contacts])
        on_a = data[:, 9:10] * data[:, 6:9] + data[:, 10:11] * data[:, 11:14] + data[:, 14:15] * data[:, 15:18]
        mine = np.array([p.body_id for p in watched])
        a_side, b_side = np.isin(ids[:, 0], mine), np.isin(ids[:, 1], mine)
        body = np.r_[ids[a_side, 0], ids[b_side, 1]]
        other = np.r_[ids[a_side, 1], ids[b_side, 0]]
        points = np.r_[data[a_side, 0:3], data[b_side, 3:6]]
        forces = np.r_[on_a[a_side], -on_a[b_side]]
        if not len(body):
            return {}
        forces = spread_contact_forces(points, forces, body * (int(ids.max()) + 1) + other)
        order = np.argsort(body, kind="stable")
        keys, starts = np.unique(body[order], return_index=True)
        return {int(k): (points[idx], forces[idx]) for k, idx in zip(keys, np.split(order, starts[1:]))}

    def _overloads(self, watched, before) -> list:
        """(piece, overloaded bond indices) of the watched pieces after a step."""
        pb = pybullet()
        params = pb.getPhysicsEngineParameters(physicsClientId=self.client)
        dt = params["fixedTimeStep"]
        gravity = np.array([params[f"gravityAcceleration{axis}"] for axis in "XYZ"])
        touching = self._contacts(watched)
        out = []
        for p in watched:
            if p.dynamic and p.body_id not in touching:
                continue  # free flight: no load but the (neglected) spin
            v0, w0, _ = before[p.body_id]
            points, forces = touching.get(p.body_id, (np.zeros((0, 3)), np.zeros((0, 3))))
            pos, rot = _pose(self.client, p.body_id)
            v, w = (np.asarray(x) for x in pb.getBaseVelocity(p.body_id, physicsClientId=self.client))
            force, moment = self._shard_loads(p, (points - pos) @ rot, forces @ rot, rot.T @ (v - v0),
                                              rot.T @ (w - w0), dt, rot.T @ gravity)
            over = self._overloaded(p, force, moment)
            if over:
                out.append((p, over))
        return out

    def _snapshot(self) -> list:
        """Pose and velocity of every body in the world. (PyBullet's own saveState / restoreState
        crash once bodies have been removed, which splitting does: measured, segfault.)"""
        pb = pybullet()
        out = []
        for k in range(pb.getNumBodies(physicsClientId=self.client)):
            body = pb.getBodyUniqueId(k, physicsClientId=self.client)
            out.append((body, pb.getBasePositionAndOrientation(body, physicsClientId=self.client),
                        pb.getBaseVelocity(body, physicsClientId=self.client)))
        return out

    def _restore(self, snapshot: list) -> None:
        pb = pybullet()
        for body, (pos, orn), (v, w) in snapshot:
            pb.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=self.client)
            pb.resetBaseVelocity(body, v, w, physicsClientId=self.client)

    def step(self) -> list:
        """One simulation step; returns the bonds broken in it.

        A step that overloads bonds is undone, the pieces split, and the step solved again (up to
        ``MAX_RESOLVES`` times): what hit a piece then meets the parts that broke off, not the
        rigid piece it was (momentum goes where the contacts put it)."""
        pb = pybullet()
        self.steps += 1
        broke = []
        for attempt in range(MAX_RESOLVES + 1):
            watched = self._watched()
            if not watched:
                pb.stepSimulation(physicsClientId=self.client)
                return broke
            before = {}
            for p in watched:
                v, w = pb.getBaseVelocity(p.body_id, physicsClientId=self.client)
                before[p.body_id] = (np.asarray(v), np.asarray(w), _pose(self.client, p.body_id)[0])
            last = attempt == MAX_RESOLVES
            snapshot = None if last else self._snapshot()
            pb.stepSimulation(physicsClientId=self.client)
            overloads = self._overloads(watched, before)
            if overloads and snapshot is not None:
                self._restore(snapshot)
            for p, over in overloads:
                v0, w0, c0 = before[p.body_id]
                broke += self._split(p, over, v0, w0, c0 if p.dynamic else None)
            if not overloads or last:
                return broke
        return broke

    def apply_impulses(self, impulses: list) -> None:
        """Impulses [(shard Body, (3,) N s)] at shards' centres of mass, all at once: each piece's
        bonds take its shards' impulses as forces over one step (and break if that is too much),
        then every resulting body gets the velocity change of the impulses on it."""
        pb = pybullet()
        dt = pb.getPhysicsEngineParameters(physicsClientId=self.client)["fixedTimeStep"]
        where = {int(i): p for p in self.intact for i in p.members}
        by_piece = {}
        for shard, impulse in impulses:
            i = self._index[id(shard)]
            by_piece.setdefault(id(where[i]), (where[i], []))[1].append((i, np.asarray(impulse, float)))
        for piece, items in by_piece.values():
            if piece.solver is None:
                continue
            pos, rot = _pose(self.client, piece.body_id)
            points = np.array([self.shards[i].offset[0] for i, _ in items])
            local = np.array([rot.T @ j for _, j in items])
            dv = dw = np.zeros(3)
            if piece.dynamic:
                dv = local.sum(0) / piece.mass
                dw = cross(points, local).sum(0) / piece.inertia
            force, moment = self._shard_loads(piece, points, local / dt, dv, dw, dt, np.zeros(3))
            over = self._overloaded(piece, force, moment)
            if over:
                v, w = pb.getBaseVelocity(piece.body_id, physicsClientId=self.client)
                self._split(piece, over, np.asarray(v), np.asarray(w), pos if piece.dynamic else None)
        where = {int(i): p for p in self.intact for i in p.members}
        change = {}
        for shard, impulse in impulses:
            piece = where[self._index[id(shard)]]
            if not piece.dynamic:
                continue
            pos, rot = _pose(self.client, piece.body_id)
            arm = self.shard_pose(shard)[0] - pos
            dv, dw = change.get(id(piece), (np.zeros(3), np.zeros(3)))
            change[id(piece)] = (dv + np.asarray(impulse) / piece.mass,
                                 dw + rot @ ((rot.T @ cross(arm, impulse)) / piece.inertia))
        for piece in self.intact:
            if id(piece) in change:
                v, w = (np.asarray(x) for x in pb.getBaseVelocity(piece.body_id, physicsClientId=self.client))
                dv, dw = change[id(piece)]
                pb.resetBaseVelocity(piece.body_id, (v + dv).tolist(), (w + dw).tolist(), physicsClientId=self.client)

    def _split(self, piece: Piece, over: list, v0, w0, centre0) -> list:
        """Break the bonds ``over`` of a piece and replace its body by one per connected part."""
        pb = pybullet()
        for k in over:
            self.joints[k].broken = True
            self.broken_log.append((self.steps, self.joints[k].path))
        parts = self._components(piece.members)
        if len(parts) == 1:  # still one piece: only its network changed
            piece.bonds = self._live_bonds(piece.members)
            self._prepare(piece)
            return [self.joints[k] for k in over]
        new = [self._merge(members, v0, w0, centre0) for members in parts]
        pb.removeBody(piece.body_id, physicsClientId=self.client)
        self.intact = [p for p in self.intact if p is not piece] + new
        return [self.joints[k] for k in over]
