"""Bond loads inside an intact piece: the forces and moments its bonds carry when the piece moves as
one rigid body under external loads, and how close each bond is to breaking.

A piece of n shards held by b bonds is statically indeterminate (b is about 5 n for Voronoi cells),
so equilibrium alone does not say what each bond carries. The loads are taken as the ones a network
of elastic bonds would carry: the weighted least-squares bond loads that balance every shard,

    minimise  sum_b u_b^T W_b^-1 u_b   subject to   A u = -f,

with u_b = (F_b, M_b) and W_b the bond's stiffness (a beam section's: axial E A, shear G A, torsion
G J, bending E I1 and E I2 about the face's axes, ``BondNetwork.stiffness``), so a load spreads the
way an elastic joint of that section would carry it. The solution is u = -W A^T (A W A^T)^-1 f.
Shards anchored to a static body need no balance (their supports take what is left). A free piece is
balanced as a whole, so one shard's equations follow from the others': it is pinned, and whatever
rounding leaves unbalanced goes to it. Pure numpy / scipy, SI units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: columns of a bond's capacity: what breaks it under each load alone, the Coulomb friction
#: coefficient by which compression across it raises its shear capacity, and the bending capacities
#: for moments halfway between e1 and e2 and between e2 and -e1 (``bonds.diagonal_moduli``)
CAPACITY_COLUMNS = ("tension", "compression", "shear", "bending1", "bending2", "torsion", "friction",
                    "bending_diagonal1", "bending_diagonal2")


def coulomb_friction(compressive: float, shear: float) -> float:
    """The friction coefficient mu of a Mohr-Coulomb material whose cohesion is the shear strength
    and whose uniaxial compressive strength is ``compressive``: a face in compression resists
    shear up to ``shear * A + mu * N``, and the worst-inclined face of a column crushes exactly at
    the compressive strength, sc = 2 c (sqrt(1 + mu^2) + mu), so mu = (k^2 - 1) / (2 k) with
    k = sc / (2 c) (0 when sc <= 2 c). Without it, Voronoi faces inclined in a compressed column
    fail in shear at twice the shear strength, whatever the compressive strength says."""
    k = compressive / (2.0 * shear)
    return max((k * k - 1.0) / (2.0 * k), 0.0)


@dataclass(frozen=True)
class BondNetwork:
    """The bonds of one piece, in one frame (metres, newtons).

    com: (n, 3) shard centres of mass; pairs: (b, 2) shard indices (the load acts on pairs[:, 1] and
    its opposite on pairs[:, 0]); point: (b, 3) where each bond acts; frame: (b, 3, 3) each bond's
    axes as columns: its normal (from pairs[:, 0] to pairs[:, 1]) and the face's principal axes e1,
    e2; stiffness: (b, 6) > 0 the weights of the local components (F_n, F_e1, F_e2, M_n, M_e1,
    M_e2); fixed: (n,) shards held by a static body (their equations are dropped).
    """

    com: np.ndarray
    pairs: np.ndarray
    point: np.ndarray
    frame: np.ndarray
    stiffness: np.ndarray
    fixed: np.ndarray


def _cross_matrices(v: np.ndarray) -> np.ndarray:
    """(k, 3, 3) matrices [v]x with [v]x @ y = v x y, for v (k, 3)."""
    z = np.zeros(len(v))
    return np.stack([np.stack([z, -v[:, 2], v[:, 1]], -1),
                     np.stack([v[:, 2], z, -v[:, 0]], -1),
                     np.stack([-v[:, 1], v[:, 0], z], -1)], 1)


def equilibrium_matrix(net: BondNetwork):
    """Sparse (6 n, 6 b) A: row block i is shard i's force and moment (about its centre of mass)
    from unit bond loads u = (F_b, M_b) per bond, column block b."""
    from scipy.sparse import coo_matrix

    n, nb = len(net.com), len(net.pairs)
    rows, cols, vals = [], [], []
    eye = np.eye(3)
    for side, sign in ((1, 1.0), (0, -1.0)):
        shard = net.pairs[:, side]
        arm = _cross_matrices(net.point - net.com[shard])  # moment of F about the shard's centre
        blocks = np.zeros((nb, 6, 6))
        blocks[:, :3, :3] = eye
        blocks[:, 3:, :3] = arm
        blocks[:, 3:, 3:] = eye
        blocks *= sign
        r = 6 * shard[:, None, None] + np.arange(6)[None, :, None]
        c = 6 * np.arange(nb)[:, None, None] + np.arange(6)[None, None, :]
        r, c = np.broadcast_arrays(r, c)
        keep = blocks != 0
        rows.append(r[keep])
        cols.append(c[keep])
        vals.append(blocks[keep])
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(6 * n, 6 * nb)).tocsr()


def stiffness_matrix(net: BondNetwork):
    """Sparse block-diagonal (6 b, 6 b) W: each bond's local stiffness turned into the piece frame."""
    from scipy.sparse import bsr_matrix

    nb = len(net.pairs)
    r = net.frame
    blocks = np.zeros((nb, 6, 6))
    blocks[:, :3, :3] = np.einsum("bij,bj,bkj->bik", r, net.stiffness[:, :3], r)
    blocks[:, 3:, 3:] = np.einsum("bij,bj,bkj->bik", r, net.stiffness[:, 3:], r)
    return bsr_matrix((blocks, np.arange(nb), np.arange(nb + 1)), shape=(6 * nb, 6 * nb)).tocsr()


class StressSolver:
    """Factorises one piece's network once; ``loads`` then costs one sparse solve per call."""

    def __init__(self, net: BondNetwork):
        from scipy.sparse.linalg import splu

        self.net = net
        a = equilibrium_matrix(net)
        fixed = np.asarray(net.fixed, bool).copy()
        if not fixed.any():  # a free piece: pin its most-bonded shard (any one would do)
            fixed[int(np.argmax(np.bincount(net.pairs.ravel(), minlength=len(net.com))))] = True
        self.free = np.flatnonzero(~fixed)
        rows = (6 * self.free[:, None] + np.arange(6)).ravel()
        self.a = a[rows]
        self.w = stiffness_matrix(net)
        k = (self.a @ self.w @ self.a.T).tocsc()
        # K is symmetric positive definite: a symmetric ordering and no pivoting (several times
        # faster to factor and to solve than SuperLU's default COLAMD)
        self.lu = splu(k, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True)) if len(rows) else None

    def loads(self, force: np.ndarray, moment: np.ndarray):
        """Bond loads (F (b, 3) N, M (b, 3) N m, piece frame: what each bond exerts on its second
        shard) that balance the shards' net external force (n, 3) and moment about their centres
        (n, 3), i.e. each shard's load minus its mass times its acceleration."""
        nb = len(self.net.pairs)
        if self.lu is None:
            return np.zeros((nb, 3)), np.zeros((nb, 3))
        f = np.c_[force, moment][self.free].ravel()
        u = -(self.w @ (self.a.T @ self.lu.solve(f)))
        u = u.reshape(nb, 6)
        return u[:, :3], u[:, 3:]

    def local_loads(self, force: np.ndarray, moment: np.ndarray) -> np.ndarray:
        """(b, 6) the bond loads in each bond's own axes: (F_n, F_e1, F_e2, M_n, M_e1, M_e2); F_n > 0
        pushes the two shards together (compression)."""
        f, m = self.loads(force, moment)
        r = self.net.frame
        return np.c_[np.einsum("bji,bj->bi", r, f), np.einsum("bji,bj->bi", r, m)]


def utilisation(local: np.ndarray, capacity: np.ndarray, isotropic: np.ndarray | None = None) -> np.ndarray:
    """(b,) load over capacity of each bond (>= 1: it breaks), from the peak stresses on its face.

    local: (b, 6) loads from ``StressSolver.local_loads``; capacity: (b, 9) in ``CAPACITY_COLUMNS``
    order (inf: never breaks that way; (b, 7): ``with_diagonals``). The loads act together on the face (area A, section moduli
    Z1, Z2 and torsion modulus Zt, read off the capacities: tension = st A, bending = st Z, ...):

    - the peak tension sigma_t = -F_n / A + sigma_b (``bending_ratio``) and the peak shear
      tau = |F_t| / A + |M_n| / Zt meet at the worst fibre (where they do on a rectangle; a bound
      elsewhere): s / 2 + sqrt(s^2 / 4 + t^2) < 1 with s = sigma_t / st and t = tau / ss. With
      ss = st (the default) that is Rankine's largest principal stress below the tensile strength
      (brittle materials crack normal to it); a shear strength of its own scales the shear;
    - the peak compression F_n / A + sigma_b below the compressive strength sc;
    - the shear below Mohr-Coulomb's limit on the face: tau A <= ss A + mu F_n (friction mu, the
      last column, times the compression across it).

    Each load alone breaks the bond at its own capacity column. An ``isotropic`` bond (a joint that
    says only breakForce and breakTorque, PhysX's semantics) compares the magnitudes |F| with its
    tension capacity and |M| with its first bending capacity."""
    with np.errstate(divide="ignore", invalid="ignore"):
        fn, ft, m = local[:, 0], np.hypot(local[:, 1], local[:, 2]), local[:, 3:]
        tension, compression, shear = capacity[:, 0], capacity[:, 1], capacity[:, 2]
        capacity = with_diagonals(capacity)
        bend = bending_ratio(m[:, 1], m[:, 2], capacity[:, [3, 7, 4, 8]])  # sigma / st
        sigma_t = _ratio(-fn, tension) + bend  # peak tension over st
        shear_force = ft + _ratio(np.abs(m[:, 0]), capacity[:, 5]) * shear  # tau A
        tau = _ratio(shear_force, shear)  # tau over ss
        rankine = sigma_t / 2 + np.sqrt(sigma_t**2 / 4 + tau**2)
        crushing = _ratio(np.maximum(fn, 0), compression) + bend * _ratio(tension, compression)
        coulomb = _ratio(shear_force, shear + capacity[:, 6] * np.maximum(fn, 0))
        out = np.nan_to_num(np.maximum(np.maximum(rankine, crushing), coulomb), nan=0.0, posinf=np.inf)
        if isotropic is not None and isotropic.any():
            iso = np.maximum(np.linalg.norm(local[:, :3], axis=1) / capacity[:, 0],
                             np.linalg.norm(local[:, 3:], axis=1) / capacity[:, 3])
            out = np.where(isotropic, np.nan_to_num(iso, nan=0.0), out)
    return out


def with_diagonals(capacity: np.ndarray) -> np.ndarray:
    """(b, 9) capacities: given (b, 9), or (b, 7) without the diagonal bending ones (a bond table
    written before them), which are then taken as a rectangle's, st sqrt(2) / (1 / Z1 + 1 / Z2): the
    face's corner at the end of both axes, what adding the two bendings assumes."""
    if capacity.shape[1] == len(CAPACITY_COLUMNS):
        return capacity
    with np.errstate(divide="ignore"):
        diagonal = np.sqrt(2.0) / (1.0 / capacity[:, 3] + 1.0 / capacity[:, 4])
    return np.c_[capacity, diagonal, diagonal]


def bending_ratio(m1: np.ndarray, m2: np.ndarray, capacity: np.ndarray) -> np.ndarray:
    """(b,) the peak bending stress over the tensile strength of b faces under moments m1, m2 (b,)
    about their axes e1, e2, from their bending capacities (b, 4) for moments at 0, 45, 90 and 135
    degrees from e1 (st Z1, st Zd1, st Z2, st Zd2).

    The peak stress of a moment at angle t is |M| h(t), h the support function of the face's corners
    (x, y) -> (y / I1, -x / I2): known exactly at the four angles (h = 1 / Z), and between two of them
    45 degrees apart bounded by the two supporting lines' corner,
    h(t) <= (h_a sin(b - t) + h_b sin(t - a)) / sin 45: exact at those angles and for a rectangle,
    never above adding |M1| / Z1 + |M2| / Z2 (docs/limits.md: how far above the corner each reads)."""
    angle = np.mod(np.arctan2(m2, m1), np.pi)  # h(t + pi) = h(t)
    sector = np.minimum((angle // (0.25 * np.pi)).astype(int), 3)
    a = sector * 0.25 * np.pi
    rows = np.arange(len(m1))
    size = np.hypot(m1, m2)
    lo, hi = capacity[rows, sector], capacity[rows, (sector + 1) % 4]
    return (_ratio(size * np.sin(a + 0.25 * np.pi - angle), lo) + _ratio(size * np.sin(angle - a), hi)) / np.sin(0.25 * np.pi)


def _ratio(load: np.ndarray, capacity: np.ndarray) -> np.ndarray:
    """load / capacity, 0 where the capacity is infinite (that way never breaks) or the load is 0."""
    out = np.where(np.isfinite(capacity), load / capacity, 0.0)
    return np.where(load == 0, 0.0, out)


@dataclass(frozen=True)
class Failure:
    """What ``progressive_failure`` found: the bonds that break (sorted indices) and the loads every
    bond carried before any broke ((b, 6) in each bond's axes, ``StressSolver.local_loads``)."""

    broken: np.ndarray
    loads: np.ndarray


def progressive_failure(net: BondNetwork, capacity: np.ndarray, isotropic: np.ndarray, force: np.ndarray,
                        moment: np.ndarray, *, solver: StressSolver | None = None, rounds: int = 12) -> Failure:
    """The bonds that break under the shards' net loads (force (n, 3), moment (n, 3): each shard's
    load minus its mass times the acceleration it took), failing progressively.

    Each round breaks the most overloaded bond (and those within ``round_share(k)`` of it) and
    solves the loads again on the bonds that are left, as long as they still hold the shards
    together: the load a broken bond carried goes to its neighbours, which may break in turn. Once
    a part comes loose the rounds stop: how the parts then move, and what still loads them, is for
    the physics step to solve again with the pieces apart. The share widens round by round (0.999,
    0.998, 0.996, ...), so a statically loaded structure breaks exactly where it is weakest while a
    shattering one needs at most ``rounds`` factorisations; after the last, every bond still over
    its capacity goes at once. ``solver``: a factorisation of ``net`` to start from."""
    from ..geometry.polygons import connected_labels

    live = np.arange(len(net.pairs))
    broken: list = []
    solver = solver or StressSolver(net)
    first = None
    for k in range(rounds + 1):
        loads = solver.local_loads(force, moment)
        first = loads if first is None else first
        util = utilisation(loads, capacity[live], isotropic[live])
        worst = float(util.max(initial=0.0))
        if worst <= 1.0:
            break
        cut = util >= max(1.0, round_share(k) * worst) if k < rounds else util > 1.0
        broken += live[cut].tolist()
        live = live[~cut]
        count, _ = connected_labels(len(net.com), net.pairs[live])
        if count > 1 or not len(live) or k == rounds:
            break
        solver = StressSolver(BondNetwork(net.com, net.pairs[live], net.point[live], net.frame[live],
                                          net.stiffness[live], net.fixed))
    return Failure(np.array(sorted(broken), dtype=np.int64), first)


def round_share(k: int) -> float:
    """Round k of ``progressive_failure`` breaks the bonds loaded to at least this share of the worst."""
    return max(1.0 - 1e-3 * 2.0**k, 0.0)
