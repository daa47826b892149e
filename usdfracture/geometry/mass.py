"""Exact mass properties of closed polyhedra: volume, centre of mass, inertia, principal axes.

Closed-form integrals over the tetrahedra that join a reference point to each triangle of a fan
triangulation of the faces (divergence theorem); no sampling. Polygons need not be triangles, and
the result is exact for any closed, consistently wound surface.
"""
from __future__ import annotations

import numpy as np

from .polygons import cross, rows
from .rotations import quaternion


def polyhedra_mass_properties(vertices, tris, tri_body, n_bodies, origin):
    """Volume, centre of mass and inertia (unit density) of closed polyhedra given by triangles.

    vertices: (nv, 3) float64; tris: (t, 3) int, wound counter-clockwise seen from outside;
    tri_body: (t,) int body of each triangle; origin: (n_bodies, 3) a point near each body (for
    precision; any point gives the same result in exact arithmetic).
    Returns (volume (n,), center_of_mass (n, 3), inertia (n, 3, 3) about the centre of mass).
    """
    o = rows(origin, tri_body)
    a = rows(vertices, tris[:, 0]) - o
    b = rows(vertices, tris[:, 1]) - o
    c = rows(vertices, tris[:, 2]) - o
    det = np.einsum("ij,ij->i", a, cross(b, c))
    volume = np.bincount(tri_body, det, minlength=n_bodies) / 6.0
    s = a + b + c
    first = np.stack([np.bincount(tri_body, det * s[:, k], minlength=n_bodies) for k in range(3)], axis=1) / 24.0
    with np.errstate(divide="ignore", invalid="ignore"):
        com_rel = first / volume[:, None]
    second = np.empty((n_bodies, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            term = a[:, i] * a[:, j] + b[:, i] * b[:, j] + c[:, i] * c[:, j] + s[:, i] * s[:, j]
            second[:, i, j] = second[:, j, i] = np.bincount(tri_body, det * term, minlength=n_bodies) / 120.0
    second -= volume[:, None, None] * com_rel[:, :, None] * com_rel[:, None, :]
    trace = np.trace(second, axis1=1, axis2=2)
    inertia = trace[:, None, None] * np.eye(3) - second
    return volume, com_rel + origin, inertia


def body_mass_properties(volume: np.ndarray, inertia_unit: np.ndarray,
                         density: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What a rigid body's mass attributes hold, for k bodies of ``volume`` (k,) and inertia at unit
    density about their centres of mass ``inertia_unit`` (k, 3, 3), at ``density``: mass (k,),
    principal moments (k, 3) ascending and the principal axes as unit quaternions (k, 4) (w, x, y, z)."""
    moments, axes = principal_axes(np.asarray(inertia_unit) * density)
    return np.asarray(volume) * density, moments, quaternion(axes)


def principal_axes(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (..., 3), ascending, and axes (..., 3, 3) as the columns of proper
    rotations (the third axis flipped where the eigenvectors form a left-handed set):
    ``inertia = axes @ diag(moments) @ axes.T``."""
    moments, axes = np.linalg.eigh(inertia)
    flip = np.linalg.det(axes) < 0
    axes[..., 2] *= np.where(flip, -1.0, 1.0)[..., None]
    return moments, axes


def union_mass_properties(volume: np.ndarray, com: np.ndarray, inertia: np.ndarray,
                          group: np.ndarray, groups: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mass properties of unions of bodies that touch but do not overlap (chunks of shards):
    volume (g,), centre of mass (g, 3) and inertia about it (g, 3, 3), at the bodies' density, from
    each body's volume (k,), centre of mass (k, 3) and inertia about its own centre (k, 3, 3) by the
    parallel-axis sum; group: (k,) which of the ``groups`` unions each body is in."""
    volume = np.asarray(volume, np.float64)
    total = np.bincount(group, volume, minlength=groups)
    centre = np.stack([np.bincount(group, volume * com[:, k], minlength=groups) for k in range(3)], 1)
    centre /= total[:, None]
    r = com - centre[group]
    shift = volume[:, None, None] * (np.einsum("ki,ki->k", r, r)[:, None, None] * np.eye(3)
                                     - r[:, :, None] * r[:, None, :])
    out = np.zeros((groups, 3, 3))
    np.add.at(out, group, inertia + shift)
    return total, centre, out
