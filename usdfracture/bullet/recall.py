"""A piece's stress solver that answers a load it has nearly seen already without a sparse solve.

A piece at rest carries almost the same loads step after step (its weight and the support under
it, turned by what little it moved), and one sparse solve of a 10 000-shard piece costs 0.2-0.5 s
here. ``RecallingSolver`` keeps the last ``RECALLED`` loads and their solutions; a new load is
first tried as the least-squares combination of those it keeps (the solution being the same
combination of theirs, the network being linear), and that answer is kept only when its own
residual, computed on the network (``A W A^T x``, three sparse products), balances the shards'
loads to within ``RECALL_TOLERANCE`` of the largest of them, as tight as the direct solve's own
backward error allows; else the direct solve runs and joins the kept ones. Same inputs, same
sequence of answers: the result is deterministic.
"""
from __future__ import annotations

import numpy as np

from ..mechanics.stress import StressSolver

RECALLED = 6  #: previous loads (and their solutions) kept per piece
#: a recalled solution must balance every shard's load to this share of the largest load component
#: (the direct solve of a 10 000-shard piece leaves about 1e-11)
RECALL_TOLERANCE = 1e-9


class RecallingSolver(StressSolver):
    """``StressSolver`` whose solves first try the span of the last ``RECALLED`` ones (module doc).
    ``solves`` and ``recalled`` count the direct solves run and the ones spared."""

    def __init__(self, net):
        super().__init__(net)
        self._rhs: list = []  # (m,) of (6 f,) loads solved directly, oldest first
        self._sol: list = []  # their solutions K^-1 f
        self.solves = 0
        self.recalled = 0

    def _matvec(self, x: np.ndarray) -> np.ndarray:
        """K x = A W A^T x without forming K."""
        return self.a @ (self.w @ (self.a.T @ x))

    def _recall(self, f: np.ndarray):
        """The solution of K x = f as a combination of the kept ones, or None when none is close
        enough (``RECALL_TOLERANCE``)."""
        if not self._rhs:
            return None
        scale = float(np.abs(f).max())
        if scale == 0.0:
            return np.zeros_like(f)
        basis = np.stack(self._rhs, axis=1)  # (6 f, m)
        c, *_ = np.linalg.lstsq(basis, f, rcond=None)
        x = np.stack(self._sol, axis=1) @ c
        if float(np.abs(f - self._matvec(x)).max()) <= RECALL_TOLERANCE * scale:
            return x
        return None

    def _solve(self, f: np.ndarray) -> np.ndarray:
        x = self._recall(f)
        if x is not None:
            self.recalled += 1
            return x
        x = self.lu.solve(f)
        self.solves += 1
        self._rhs.append(f.copy())
        self._sol.append(x)
        del self._rhs[:-RECALLED], self._sol[:-RECALLED]
        return x

    def loads(self, force: np.ndarray, moment: np.ndarray):
        nb = len(self.net.pairs)
        if self.lu is None:
            return np.zeros((nb, 3)), np.zeros((nb, 3))
        f = np.c_[force, moment][self.free].ravel()
        u = -(self.w @ (self.a.T @ self._solve(f)))
        u = u.reshape(nb, 6)
        return u[:, :3], u[:, 3:]
