"""Glued shards as intact pieces (the cluster model, ``load(glue_model="cluster")``): each piece is
one PyBullet compound body, its bonds break from the loads it carries, and a piece whose bonds
break splits into new bodies.

After each step the loads on every shard of a piece are what touched it, gravity, and its mass
times the acceleration the piece took as a rigid body; the bonds balance them as an elastic network
would (``usdfracture.mechanics.stress``). What touches a piece is spread over the faces of its hulls that lie
on the touching body (the contact *patch*), not over the few contact points PyBullet happens to
report: a piece resting on the ground presses on its whole base, however many points the solver
kept; a piece resting on its supports has its contacts balanced to its weight (``statics``). Each
bond's loads are combined into its face's peak stresses (``stress.utilisation``), and failure is
progressive: the most overloaded bonds break first, the loads are solved again on what is left
(a part that came loose moves as a free body and carries only its own inertia), and so on until no
bond is over its limit. Then the step is undone, the piece split into its connected parts, and the
step solved again, so what hit the piece meets the parts that broke off. Centripetal and gyroscopic
loads of a spinning piece are left out; with substeps the contact forces are the last substep's.

Impulses applied from outside (``apply_impulses``) load the bonds the same way, as a force over one
step, before they change any velocity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import rotations
from ..geometry.polygons import connected_labels, cross
from ..mechanics.stress import CAPACITY_COLUMNS, BondNetwork, StressSolver, progressive_failure, utilisation
from .recall import RecallingSolver
from .quiet import pybullet
from .shapes import body_pose, carried_pose, hull_compound, offset_hull, set_ccd
from .statics import at_rest, balance_to_rest, couple_forces, spread_forces

NEAREST_HULLS = 8  #: candidate hulls tried per contact point without a patch (nearest by centre)
MAX_RESOLVES = 8  #: at most this many re-solves of one step (each after the pieces that broke split)
PATCH_COS = math.cos(math.radians(20.0))  #: a patch face faces the push within 20 degrees
SAME_PATCH_COS = math.cos(math.radians(1.0))  #: a contact whose normal turned less than this keeps its patch
@dataclass
class Piece:
    """One intact piece: the PyBullet body carrying it, its shards and their bonds (indices), and what
    its loads are computed with (None when nothing in it can break): the stress solver, the hull
    faces contacts are spread over, and the lookup of the nearest hull."""

    body_id: int
    members: np.ndarray
    bonds: np.ndarray
    dynamic: bool
    mass: float
    inertia: np.ndarray  # (3,) principal moments
    solver: StressSolver | None = None
    faces: tuple | None = None  # (centroids (f, 3), areas (f,), normals (f, 3), owner (f,)) piece frame
    lookup: tuple | None = None
    shard_com: np.ndarray | None = None
    shard_mass: np.ndarray | None = None
    shard_inertia: np.ndarray | None = None
    size: float = 0.0  # largest extent of the shards' centres (m)
    capacity: np.ndarray | None = None  # (b, 9) of its bonds, in piece.bonds order
    isotropic: np.ndarray | None = None
    loads: np.ndarray | None = None  # (b, 6) what its bonds carried at the last solve, in their axes
    patches: dict = field(default_factory=dict)  # touching body's box -> (normal, mean, face indices) last seen


@dataclass
class ClusterModel:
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
        self._broken = np.zeros(len(self.joints), bool)
        self._hulls: dict = {}  # shard index -> its hulls' faces in its base frame (``_local_hulls``)
        for members in self._components(range(len(self.shards))):
            old = sorted({self.shards[i].body_id for i in members})
            self.intact.append(self._merge(members, inherit=True))
            for body_id in old:
                pybullet().removeBody(body_id, physicsClientId=self.client)

    # --- topology -------------------------------------------------------------------------------

    def _live_bonds(self, members) -> np.ndarray:
        inside = np.zeros(len(self.shards), bool)
        inside[list(members)] = True
        return np.flatnonzero(~self._broken & inside[self._ends[:, 0]] & inside[self._ends[:, 1]])

    def _components(self, members) -> list:
        """The connected parts (lists of shard indices, each sorted, by their first shard) of
        ``members`` under the live bonds."""
        members = np.asarray(sorted(members), int)
        local = np.full(len(self.shards), -1)
        local[members] = np.arange(len(members))
        live = self._live_bonds(members)
        _, label = connected_labels(len(members), local[self._ends[live]])
        order: dict = {}
        for k, lab in enumerate(label):
            order.setdefault(lab, []).append(int(members[k]))
        return list(order.values())

    def pieces(self) -> list:
        """The intact pieces, each a set of shard prim paths."""
        return [{self.shards[i].path for i in p.members} for p in self.intact]

    def bond_loads(self) -> dict:
        """{joint path: (6,) loads in the bond's axes (F_n, F_e1, F_e2 N, M_n, M_e1, M_e2 N m; F_n > 0
        compression)} of the bonds of every piece solved in the last step."""
        return {self.joints[k].path: p.loads[i] for p in self.intact if p.loads is not None
                for i, k in enumerate(p.bonds)}

    def bond_utilisation(self) -> dict:
        """{joint path: load over capacity (``stress.utilisation``; >= 1 breaks)} of the bonds solved
        in the last step."""
        out = {}
        for p in self.intact:
            if p.loads is not None:
                u = utilisation(p.loads, p.capacity, p.isotropic)
                out.update({self.joints[k].path: float(x) for k, x in zip(p.bonds, u)})
        return out

    def describe(self) -> str:
        multi = sum(len(p.members) > 1 for p in self.intact)
        return f"bonds; {multi} intact piece(s) simulated as compound bodies (cluster model)"

    # --- bodies ---------------------------------------------------------------------------------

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
            inertia += r @ np.diag(s.principal_moments) @ r.T + m * (d @ d * np.eye(3) - np.outer(d, d))
        from ..geometry.mass import principal_axes

        moments, axes = principal_axes(inertia)
        if inherit and dynamic:
            v0, w0, centre0 = self._momentum_velocity(shards, poses, masses, centre, inertia)
        # one margin for the body: hulls eroded by a larger one grow back by the difference
        margin = min(s.margin for s in shards)
        hulls = []
        for i, s, (p, r) in zip(members, shards, poses):
            s.offset = (axes.T @ (p - centre), axes.T @ r)
            grown = s.hulls
            if s.margin != margin:
                grown = [offset_hull(h, s.margin - margin, eq) for h, (eq, _, _) in zip(s.hulls, self._local_hulls(int(i)))]
            hulls += [h @ s.offset[1].T + s.offset[0] for h in grown]
        if len(hulls) == 1:
            shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=hulls[0].tolist(), physicsClientId=self.client)
        else:
            shape = hull_compound(pb, hulls, self.client)
        mass = float(masses.sum()) if dynamic else 0.0
        body_id = pb.createMultiBody(baseMass=mass, baseCollisionShapeIndex=shape, basePosition=centre.tolist(),
                                     baseOrientation=rotations.to_xyzw(rotations.quaternion(axes)).tolist(),
                                     useMaximalCoordinates=len(hulls) == 1, physicsClientId=self.client)
        pb.changeDynamics(body_id, -1, mass=mass, localInertiaDiagonal=(moments if dynamic else np.zeros(3)).tolist(),
                          lateralFriction=shards[0].friction, restitution=shards[0].restitution, linearDamping=0.0,
                          angularDamping=0.0, collisionMargin=margin,
                          physicsClientId=self.client)
        if dynamic and len(shards) == 1 and len(hulls) == 1:  # a shard on its own: its base frame is the body's
            set_ccd(pb, body_id, shards[0].ccd_radius, self.client)
        if dynamic and centre0 is not None:
            pb.resetBaseVelocity(body_id, (v0 + np.cross(w0, centre - centre0)).tolist(), list(w0),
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
            angular += r @ (s.principal_moments * (r.T @ w)) + m * np.cross(p - centre, v)
        return momentum / masses.sum(), np.linalg.solve(inertia, angular), centre

    def shard_pose(self, s):
        """World pose of a shard's base frame: (position (3,) m, rotation matrix (3, 3))."""
        return carried_pose(self.client, s.body_id, s.offset)

    # --- loads ----------------------------------------------------------------------------------

    def _prepare(self, piece: Piece) -> None:
        """Stress solver, contact patch faces and hull lookup of a piece with breakable bonds."""
        from scipy.spatial import cKDTree

        bonds = [self.joints[k] for k in piece.bonds]
        piece.loads = None
        if not any(np.isfinite(j.capacity).any() for j in bonds):
            piece.solver = None
            return
        members = piece.members
        shards = [self.shards[i] for i in members]
        piece.shard_com = np.array([s.offset[0] for s in shards])
        piece.shard_mass = np.array([s.mass for s in shards])
        rot = np.array([s.offset[1] for s in shards])
        piece.shard_inertia = np.einsum("nij,nj,nkj->nik", rot, [s.principal_moments for s in shards], rot)
        piece.size = float(np.ptp(piece.shard_com, axis=0).max())
        piece.solver = RecallingSolver(self._network(piece, members))
        piece.capacity = np.array([j.capacity for j in bonds]).reshape(-1, len(CAPACITY_COLUMNS))
        piece.isotropic = np.array([j.isotropic for j in bonds], bool)
        centres, owner, planes = [], [], []
        fc, fa, fn, fo = [], [], [], []
        for k, (i, s) in enumerate(zip(members, shards)):
            r, t = s.offset[1], s.offset[0]
            for h, (eq, simplices, area) in zip(s.hulls, self._local_hulls(int(i))):
                world = h @ r.T + t
                normal = eq[:, :3] @ r.T
                centres.append(world.mean(0))
                owner.append(k)
                planes.append(np.c_[normal, eq[:, 3] - normal @ t])
                fc.append(world[simplices].mean(axis=1))
                fa.append(area)
                fn.append(normal)
                fo.append(np.full(len(simplices), k))
        width = max(len(p) for p in planes)
        padded = np.zeros((len(planes), width, 4))
        padded[:, :, 3] = -np.inf  # a padding plane never is the farthest
        for k, p in enumerate(planes):
            padded[k, :len(p)] = p
        piece.lookup = (cKDTree(np.array(centres)), np.array(owner), padded)
        piece.faces = (np.vstack(fc), np.concatenate(fa), np.vstack(fn), np.concatenate(fo))

    def _local_hulls(self, i: int) -> list:
        """[(face planes (f, 4), triangles (f, 3) vertex indices, areas (f,))] of shard i's hulls in
        its own base frame: computed once per shard (a piece that splits prepares its parts again)."""
        from scipy.spatial import ConvexHull

        if i not in self._hulls:
            out = []
            for h in self.shards[i].hulls:
                hull = ConvexHull(h)
                tri = h[hull.simplices]
                area = 0.5 * np.linalg.norm(cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
                out.append((hull.equations, hull.simplices, area))
            self._hulls[i] = out
        return self._hulls[i]

    def _network(self, piece: Piece, members: np.ndarray, bond_ids=None) -> BondNetwork:
        """The ``BondNetwork`` of ``members`` (global shard indices, in piece order) and their live
        bonds ``bond_ids`` (default all), in the piece frame."""
        local = {int(s): k for k, s in enumerate(members)}
        bond_ids = piece.bonds if bond_ids is None else bond_ids
        bonds = [self.joints[k] for k in bond_ids]
        off = {int(i): self.shards[i].offset for i in members}
        point = np.array([off[j.a][1] @ j.point + off[j.a][0] for j in bonds]).reshape(-1, 3)
        frame = np.array([off[j.a][1] @ j.frame for j in bonds]).reshape(-1, 3, 3)
        com = np.array([off[int(i)][0] for i in members])
        return BondNetwork(com, np.array([[local[j.a], local[j.b]] for j in bonds], int).reshape(-1, 2), point, frame,
                           np.array([j.stiffness for j in bonds]).reshape(-1, 6),
                           np.array([not self.shards[i].dynamic for i in members]))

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

    def _patch(self, piece: Piece, points, forces, normal_force, other_box, to_world):
        """(entry, faces): the contact of one touching body spread over the piece's hull faces that
        lie on it, entry = (points (f, 3), forces (f, 3), owner (f,)), piece frame, with the
        contact's total force and moment, or None when no face lies flat on it (an edge or corner
        contact: its points stand) or the faces cannot carry its moment; faces: the indices (into
        ``piece.faces``) of the faces that lie on it (maybe none).

        normal_force: (q, 3) the normal part of each contact force (into the piece). A face lies on
        the touching body when its outward normal opposes the contact normal (within 20 degrees),
        the contact points lie in its plane (to 4 collision margins) and it is within the body's
        bounding box."""
        total = forces.sum(axis=0)
        press = normal_force.sum(axis=0)
        if not np.linalg.norm(press) > 0:
            return None, np.zeros(0, int)
        push = press / np.linalg.norm(press)  # the contact normal, into the piece
        centroid, area, normal, owner = piece.faces
        margin = max(self.shards[i].margin for i in piece.members)
        tol = 4.0 * margin + 1e-4 * piece.size
        weight = np.linalg.norm(normal_force, axis=1)
        mean = weight @ points / weight.sum()  # where the contact presses
        key = (other_box[0].tobytes(), other_box[1].tobytes())
        cached = piece.patches.get(key)
        if cached is not None and cached[0] @ push > SAME_PATCH_COS and np.abs(cached[1] - mean).max() <= tol:
            sel = cached[2]  # the same contact as last step (a resting piece): the same faces
        else:
            sel = (normal @ push < -PATCH_COS) & (np.abs(np.einsum("fi,fi->f", mean - centroid, normal)) <= tol)
            if sel.any():
                world = centroid[sel] @ to_world[1].T + to_world[0]
                lo, hi = other_box
                sel[np.flatnonzero(sel)] = np.all((world >= lo - tol) & (world <= hi + tol), axis=1)
            sel = np.flatnonzero(sel)
            piece.patches[key] = (push, mean, sel)
        if not len(sel):
            return None, sel
        c = centroid[sel]
        moment = cross(points, forces).sum(axis=0)
        spread = spread_forces(c, area[sel], total, moment)
        size = float(np.linalg.norm(total))
        if np.linalg.norm(cross(c, spread).sum(axis=0) - moment) > 1e-6 * size * (piece.size + 1e-3):
            return None, sel  # the faces cannot carry the contact's moment (a patch narrower than the contact)
        return (c, spread, owner[sel]), sel

    def _external_loads(self, piece, contacts, gravity):
        """External force (n, 3) and moment (n, 3) about their centres on each shard of a piece
        (piece frame): what touched it (``contacts``: [(points (q, 3), forces (q, 3), owner (q,) or
        None, ...)]) and gravity (3,)."""
        com = piece.shard_com
        force = piece.shard_mass[:, None] * gravity
        moment = np.zeros_like(force)
        for points, forces, who, *_ in contacts:
            if who is None:
                who = self._owners(piece, points)
            np.add.at(force, who, forces)
            np.add.at(moment, who, cross(points - com[who], forces))
        return force, moment

    def _failures(self, piece: Piece, external, a, alpha) -> list:
        """Bonds (global indices) that break when the piece takes the rigid acceleration (a, alpha)
        (of its origin, piece frame) under the ``external`` loads ((n, 3), (n, 3)) on its shards:
        ``stress.progressive_failure``."""
        com = piece.shard_com
        f, m = external
        failure = progressive_failure(piece.solver.net, piece.capacity, piece.isotropic,
                                      f - piece.shard_mass[:, None] * (a + np.cross(alpha, com)),
                                      m - piece.shard_inertia @ alpha, solver=piece.solver)
        piece.loads = failure.loads
        return piece.bonds[failure.broken].tolist()

    # --- stepping -------------------------------------------------------------------------------

    def _watched(self) -> list:
        return [p for p in self.intact if p.solver is not None]

    def _contacts(self, watched) -> dict:
        """The last step's contacts on each watched piece: body id -> [(points (q, 3), forces on the
        piece (q, 3), owner (q,) or None, touching body id, indices of the piece's faces that lie on
        it)], piece frame, one entry per touching body (spread over its patch where that carries it).
        One query for the world."""
        pb = pybullet()
        contacts = pb.getContactPoints(physicsClientId=self.client)
        if not contacts:
            return {}
        ids = np.array([(c[1], c[2]) for c in contacts])
        data = np.array([c[5] + c[6] + c[7] + (c[9], c[10]) + c[11] + (c[12],) + c[13] for c in contacts])
        normal_on_a = data[:, 9:10] * data[:, 6:9]  # contactNormalOnB points from B into A
        on_a = normal_on_a + data[:, 10:11] * data[:, 11:14] + data[:, 14:15] * data[:, 15:18]
        by_id = {p.body_id: p for p in watched}
        mine = np.array(list(by_id))
        a_side, b_side = np.isin(ids[:, 0], mine), np.isin(ids[:, 1], mine)
        body = np.r_[ids[a_side, 0], ids[b_side, 1]]
        other = np.r_[ids[a_side, 1], ids[b_side, 0]]
        points = np.r_[data[a_side, 0:3], data[b_side, 3:6]]
        forces = np.r_[on_a[a_side], -on_a[b_side]]
        pressing = np.r_[normal_on_a[a_side], -normal_on_a[b_side]]
        out: dict = {}
        if not len(body):  # contacts elsewhere in the world, none on a watched piece
            return out
        group = body * (int(ids.max()) + 1) + other
        order = np.argsort(group, kind="stable")
        keys, starts = np.unique(group[order], return_index=True)
        for idx in np.split(order, starts[1:]):
            piece = by_id[int(body[idx[0]])]
            pos, rot = body_pose(self.client, piece.body_id)
            local_p, local_f = (points[idx] - pos) @ rot, forces[idx] @ rot
            lo, hi = pb.getAABB(int(other[idx[0]]), physicsClientId=self.client)
            entry, faces = self._patch(piece, local_p, local_f, pressing[idx] @ rot,
                                       (np.asarray(lo), np.asarray(hi)), (pos, rot))
            if entry is None:
                entry = (local_p, spread_forces(local_p, np.ones(len(local_p)), local_f.sum(0),
                                          cross(local_p, local_f).sum(0)), None)
            out.setdefault(piece.body_id, []).append(entry + (int(other[idx[0]]), faces))
        return out

    def _overloads(self, watched, before) -> list:
        """(piece, broken bond indices) of the watched pieces after a step."""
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
            pos, rot = body_pose(self.client, p.body_id)
            v, w = (np.asarray(x) for x in pb.getBaseVelocity(p.body_id, physicsClientId=self.client))
            a, alpha = (rot.T @ (v - v0) / dt, rot.T @ (w - w0) / dt) if p.dynamic else (np.zeros(3), np.zeros(3))
            contacts = touching.get(p.body_id, [])
            if p.dynamic and self._resting(p, v0, w0, contacts, rot.T @ gravity, dt):
                contacts, a, alpha = self._static_contacts(p, contacts, rot.T @ gravity), 0 * a, 0 * a
            external = self._external_loads(p, contacts, rot.T @ gravity)
            broken = self._failures(p, external, a, alpha)
            if broken:
                out.append((p, broken))
        return out

    def _motion(self, piece: Piece) -> tuple:
        """(v (3,) m/s, w (3,) rad/s, centre of mass (3,) m) of a piece's body now, world frame."""
        v, w = pybullet().getBaseVelocity(piece.body_id, physicsClientId=self.client)
        return np.asarray(v), np.asarray(w), body_pose(self.client, piece.body_id)[0]

    def _static_contacts(self, piece: Piece, contacts: list, gravity: np.ndarray) -> list:
        """The contacts of a resting piece corrected to hold it in equilibrium under ``gravity`` (3,)
        m/s^2 (piece frame): each contact as a uniform pressure on the faces that lie on its body,
        where it has such faces, then the least correction (a linear field over all their points, ``spread_forces``) after
        which they balance its weight and the weight's moment exactly, so its bonds carry statics.

        (``statics``: why.)"""
        centroid, area, _, owner = piece.faces
        points, weights, forces, owners = [], [], [], []
        for pts, f, who, _, faces in contacts:
            if len(faces):  # a flat support: its load as a uniform pressure on the faces that lie on it
                c, a = centroid[faces], area[faces]
                points.append(c)
                weights.append(a)
                forces.append(a[:, None] * (f.sum(0) / a.sum()))
                owners.append(owner[faces])
            else:
                points.append(pts)
                weights.append(np.ones(len(pts)))
                forces.append(f)
                owners.append(self._owners(piece, pts) if who is None else who)
        points, weights, forces = np.vstack(points), np.concatenate(weights), np.vstack(forces)
        owners = np.concatenate(owners)
        forces, couple = balance_to_rest(points, weights, forces, piece.mass * gravity,
                                         np.cross(piece.shard_mass @ piece.shard_com, gravity))
        out = [(points, forces, owners)]
        if np.linalg.norm(couple) > 1e-9 * np.linalg.norm(piece.mass * gravity) * max(piece.size, 1e-3):
            # on the shard that bears the most: where the solver's points stood on too narrow a line
            share = np.bincount(owners, np.linalg.norm(forces, axis=1), minlength=len(piece.members))
            k = int(np.argmax(share))
            pts, fs = couple_forces(piece.shard_com[k], couple, 0.25 * max(piece.size, 1e-3))
            out.append((pts, fs, np.array([k, k])))
        return out

    def _resting(self, piece: Piece, v0, w0, contacts, gravity, dt: float) -> bool:
        """The piece rests on what touches it (``statics.at_rest``), from its motion (v0, w0) before
        the step and that of every body touching it."""
        if not contacts:
            return False
        pb = pybullet()
        others = [pb.getBaseVelocity(other, physicsClientId=self.client) for *_, other, _ in contacts]
        return at_rest([(v0, w0)] + others, piece.size, sum(f.sum(axis=0) for _, f, *_ in contacts),
                       piece.mass * gravity, gravity, dt)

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
            before = {p.body_id: self._motion(p) for p in watched}
            last = attempt == MAX_RESOLVES
            snapshot = None if last else self._snapshot()
            pb.stepSimulation(physicsClientId=self.client)
            overloads = self._overloads(watched, before)
            if overloads and snapshot is not None:
                self._restore(snapshot)
            for p, over in overloads:
                # undone: the parts start from the piece's motion before the step; kept (the last
                # attempt): from its motion after it, which holds what the step's contacts gave it
                v0, w0, c0 = before[p.body_id] if snapshot is not None else self._motion(p)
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
        for _ in range(MAX_RESOLVES + 1):  # the parts that break off meet the impulses again
            if not self._impulse_failures(impulses, dt):
                break
        where = {int(i): p for p in self.intact for i in p.members}
        change = {}
        for shard, impulse in impulses:
            piece = where[self._index[id(shard)]]
            if not piece.dynamic:
                continue
            pos, rot = body_pose(self.client, piece.body_id)
            arm = self.shard_pose(shard)[0] - pos
            dv, dw = change.get(id(piece), (np.zeros(3), np.zeros(3)))
            change[id(piece)] = (dv + np.asarray(impulse) / piece.mass,
                                 dw + rot @ ((rot.T @ np.cross(arm, impulse)) / piece.inertia))
        for piece in self.intact:
            if id(piece) in change:
                v, w = (np.asarray(x) for x in pb.getBaseVelocity(piece.body_id, physicsClientId=self.client))
                dv, dw = change[id(piece)]
                pb.resetBaseVelocity(piece.body_id, (v + dv).tolist(), (w + dw).tolist(), physicsClientId=self.client)

    def _impulse_failures(self, impulses: list, dt: float) -> bool:
        """Break what the impulses over one step ``dt`` overload in the intact pieces (each piece
        taking the rigid motion they give it); True when some piece split."""
        pb = pybullet()
        where = {int(i): p for p in self.intact for i in p.members}
        by_piece: dict = {}
        for shard, impulse in impulses:
            i = self._index[id(shard)]
            by_piece.setdefault(id(where[i]), (where[i], []))[1].append((i, np.asarray(impulse, float)))
        split = False
        for piece, items in by_piece.values():
            if piece.solver is None:
                continue
            pos, rot = body_pose(self.client, piece.body_id)
            local = {int(s): k for k, s in enumerate(piece.members)}
            who = np.array([local[i] for i, _ in items])
            points = piece.shard_com[who]
            forces = np.array([rot.T @ j for _, j in items]) / dt
            a = alpha = np.zeros(3)
            if piece.dynamic:
                a = forces.sum(0) / piece.mass
                alpha = cross(points, forces).sum(0) / piece.inertia
            external = self._external_loads(piece, [(points, forces, who)], np.zeros(3))
            broken = self._failures(piece, external, a, alpha)
            if broken:
                v, w = pb.getBaseVelocity(piece.body_id, physicsClientId=self.client)
                parts = len(self.intact)
                self._split(piece, broken, np.asarray(v), np.asarray(w), pos if piece.dynamic else None)
                split |= len(self.intact) > parts
        return split

    def _split(self, piece: Piece, over: list, v0, w0, centre0) -> list:
        """Break the bonds ``over`` of a piece and replace its body by one per connected part."""
        pb = pybullet()
        for k in over:
            self.joints[k].broken = True
            self._broken[k] = True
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
