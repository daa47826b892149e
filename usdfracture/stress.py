"""Bond loads inside an intact piece: the forces and moments its bonds carry when the piece moves as
one rigid body under external loads.

A piece of n shards held by b bonds is statically indeterminate (b is about 5 n for Voronoi cells),
so equilibrium alone does not say what each bond carries. The loads are taken as the ones a network
of elastic bonds would carry: the least-squares bond loads, each bond weighted by its capacity, that
balance every shard,

    minimise  sum_b |F_b|^2 / k_b + |M_b|^2 / (k_b w_b^2)   subject to   A u = -f,

with k_b the bond's break force (its area times the strength, so a uniform load spreads in proportion
to capacity) and w_b its lever (break torque / break force). The solution is u = -W A^T (A W A^T)^-1 f.
Shards anchored to a static body need no balance (their supports take what is left). A free piece is
balanced as a whole, so one shard's equations follow from the others': it is pinned, and whatever
rounding leaves unbalanced goes to it. Pure numpy / scipy, SI units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BondNetwork:
    """The bonds of one piece, in one frame (metres, newtons).

    com: (n, 3) shard centres of mass; pairs: (b, 2) shard indices (the load acts on pairs[:, 1] and
    its opposite on pairs[:, 0]); point: (b, 3) where each bond acts; capacity: (b,) break force (N,
    finite and > 0: the weights); lever: (b,) break torque / break force (m, > 0); fixed: (n,) shards
    held by a static body (their equations are dropped).
    """

    com: np.ndarray
    pairs: np.ndarray
    point: np.ndarray
    capacity: np.ndarray
    lever: np.ndarray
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


class StressSolver:
    """Factorises one piece's network once; ``loads`` then costs one sparse solve per call."""

    def __init__(self, net: BondNetwork):
        from scipy.sparse import diags
        from scipy.sparse.linalg import splu

        self.net = net
        a = equilibrium_matrix(net)
        fixed = np.asarray(net.fixed, bool).copy()
        if not fixed.any():  # a free piece: pin its heaviest-bonded shard (any one would do)
            fixed[int(np.argmax(np.bincount(net.pairs.ravel(), minlength=len(net.com))))] = True
        self.free = np.flatnonzero(~fixed)
        rows = (6 * self.free[:, None] + np.arange(6)).ravel()
        self.a = a[rows]
        w = np.repeat(np.c_[net.capacity, net.capacity * net.lever**2], 3, axis=1).ravel()
        self.w = diags(w)
        k = (self.a @ self.w @ self.a.T).tocsc()
        # K is symmetric positive definite: a symmetric ordering and no pivoting (measured on a
        # 1000-shard cube: factor 0.24 s, solve 4.4 ms; the default COLAMD 0.73 s, 8.7 ms)
        self.lu = splu(k, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True)) if len(rows) else None

    def loads(self, force: np.ndarray, moment: np.ndarray):
        """Bond loads (F (b, 3) N, M (b, 3) N m) that balance the shards' net external force (n, 3)
        and moment about their centres (n, 3), i.e. each shard's load minus its mass times its
        acceleration."""
        nb = len(self.net.pairs)
        if self.lu is None:
            return np.zeros((nb, 3)), np.zeros((nb, 3))
        f = np.c_[force, moment][self.free].ravel()
        u = -(self.w @ (self.a.T @ self.lu.solve(f)))
        u = u.reshape(nb, 6)
        return u[:, :3], u[:, 3:]

    def over_limit(self, force: np.ndarray, moment: np.ndarray, break_force: np.ndarray,
                   break_torque: np.ndarray) -> np.ndarray:
        """Indices of the bonds whose force or moment exceeds its limit (b,) under these loads."""
        f, m = self.loads(force, moment)
        return np.flatnonzero((np.linalg.norm(f, axis=1) > break_force) |
                              (np.linalg.norm(m, axis=1) > break_torque))
