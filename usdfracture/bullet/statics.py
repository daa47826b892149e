"""Contact loads as statics sees them: a linear field of forces over contact points, and what a
body resting on its supports carries.

A solver's first steps of contact share a body's weight unevenly among its points (measured: one
step put 92 % of a column's weight on one of two contacts, and a standing column's base bond took
4.7x its static stress in bending); the loads of a resting support are the ones that keep the body
at rest. So where a body (or a glued piece) and everything touching it move slower than gravity
adds in ``QUASI_STATIC_STEPS`` steps, and its contacts bear at least ``SUPPORTED_SHARE`` of its
weight, the glue models correct its contacts by the least linear field that balances it exactly
(``balance_to_rest``). A hit (a touching body moving) is taken as the solver gives it.
"""
from __future__ import annotations

import numpy as np

from ..geometry.polygons import cross

#: a body rests on its supports when it and what touches it moved slower than what gravity adds in
#: this many steps (0.08 m/s at 240 Hz)
QUASI_STATIC_STEPS = 2.0
SUPPORTED_SHARE = 0.5  #: ... and its contacts bore at least this share of its weight (3,)
BALANCE_RCOND = 1e-6  #: moments the contact points span less than this (relative) go to a couple


def resting_speed(gravity: np.ndarray, dt: float) -> float:
    """The speed (m/s) below which a body counts as resting: what gravity (3,) m/s^2 adds in
    ``QUASI_STATIC_STEPS`` steps of ``dt`` s (0 without gravity: nothing rests)."""
    return QUASI_STATIC_STEPS * float(np.linalg.norm(gravity)) * dt


def at_rest(motions: list, size: float, contact_force: np.ndarray, weight: np.ndarray, gravity: np.ndarray,
            dt: float) -> bool:
    """A body (or glued piece) rests on what touches it: every one of ``motions`` [(v (3,) m/s,
    w (3,) rad/s)] (its own and those of the bodies touching it, before the step) is slower than
    ``resting_speed`` at ``size`` m from its centre, and the ``contact_force`` (3,) N bears its
    ``weight`` (3,) N (``supported``)."""
    speed = resting_speed(gravity, dt)
    if not supported(contact_force, weight):
        return False
    return all(np.linalg.norm(v) + np.linalg.norm(w) * size < speed for v, w in motions)


def supported(contact_force: np.ndarray, weight: np.ndarray) -> bool:
    """The total contact force (3,) N bears at least ``SUPPORTED_SHARE`` of the ``weight`` (3,) N
    (a body that touches something as it comes loose is not held by it)."""
    w2 = float(weight @ weight)
    return w2 > 0 and float(-contact_force @ weight) >= SUPPORTED_SHARE * w2


def balance_to_rest(points: np.ndarray, weights: np.ndarray, forces: np.ndarray, weight: np.ndarray,
                    weight_moment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(forces (q, 3), couple (3,)): the contact ``forces`` (q, 3) at ``points`` (q, 3) plus the
    least correction (a linear field in the ``weights`` (q,), ``spread_forces``) after which they
    balance a body's ``weight`` (3,) N and its moment ``weight_moment`` (3,) N m about the origin,
    and the couple (N m) still needed where the points cannot carry it (one point, or a line of them
    about its own direction: the face the solver touched on is wider than the points it reported)."""
    residual = forces.sum(axis=0) + weight
    residual_moment = cross(points, forces).sum(axis=0) + weight_moment
    # a line of points carries no moment about itself: directions the points barely span (below
    # 1e-6 of the widest) are left to the couple instead of fields far larger than the weight
    out = forces + spread_forces(points, weights, -residual, -residual_moment, rcond=BALANCE_RCOND)
    return out, -(cross(points, out).sum(axis=0) + weight_moment)


def couple_forces(centre: np.ndarray, couple: np.ndarray, arm: float) -> tuple[np.ndarray, np.ndarray]:
    """(points (2, 3), forces (2, 3)): two opposite forces ``arm`` m either side of ``centre`` (3,)
    whose moment is ``couple`` (3,) N m and whose sum is 0 (a couple given to code that takes forces)."""
    size = float(np.linalg.norm(couple))
    if not size > 0:
        return np.array([centre, centre]), np.zeros((2, 3))
    helper = np.eye(3)[int(np.argmin(np.abs(couple)))]
    u = np.cross(couple / size, helper)
    u *= arm / np.linalg.norm(u)
    f = np.cross(couple, u) / (2.0 * arm * arm)
    return np.array([centre + u, centre - u]), np.array([f, -f])


def spread_forces(points: np.ndarray, weights: np.ndarray, force: np.ndarray, moment: np.ndarray, *,
                  rcond: float = 1e-9) -> np.ndarray:
    """(q, 3) forces at ``points`` (q, 3) with total ``force`` (3,) and total moment ``moment`` (3,)
    about the origin, least-squares in the weights (q,): f_k = w_k (F / W + mu x r_k), r_k from the
    weighted centroid, mu = J^-1 M (J = sum w |r|^2 I - w r r^T): a linear pressure field over them.

    How a rigid body's weight is shared among its contact points is the solver's arbitrary choice
    (measured: PyBullet put 11.6 kN, half the weight of a 1000-shard cube, on one bottom shard); a
    rigid piece cannot tell, but its bonds can."""
    total_w = float(weights.sum())
    centre = weights @ points / total_w
    r = points - centre
    about = moment - np.cross(centre, force)
    j = (weights * (r * r).sum(1)).sum() * np.eye(3) - np.einsum("q,qi,qj->ij", weights, r, r)
    mu = np.linalg.pinv(j, rcond=rcond, hermitian=True) @ about
    return weights[:, None] * (force / total_w + cross(np.broadcast_to(mu, r.shape), r))
