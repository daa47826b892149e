"""Rotations, in one convention for the whole package.

- A rotation matrix ``R`` (3, 3) acts on column vectors: ``x_world = R @ x_local``; its columns are
  the local axes in the world. (USD's ``Gf`` matrices act on row vectors, ``x @ M``: their rotation
  part is ``M[:3, :3].T`` in this convention.)
- A quaternion is ``(w, x, y, z)``, USD's order. PyBullet and SciPy use ``(x, y, z, w)``: convert
  with ``to_xyzw`` / ``from_xyzw`` where their calls are made, nowhere else.

Every function takes one rotation ((4,) or (3, 3)) or a batch ((n, 4) or (n, 3, 3)); single ones go
through plain-Python arithmetic, far cheaper than numpy's per-call overhead on tiny arrays (the
loader converts per body).
"""
from __future__ import annotations

import math

import numpy as np

IDENTITY = np.eye(3)
IDENTITY.setflags(write=False)


def to_xyzw(q: np.ndarray) -> np.ndarray:
    """(..., 4) (w, x, y, z) -> (x, y, z, w)."""
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def from_xyzw(q: np.ndarray) -> np.ndarray:
    """(..., 4) (x, y, z, w) -> (w, x, y, z)."""
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def from_gf(q) -> np.ndarray:
    """(4,) (w, x, y, z) of a ``Gf.Quatf`` / ``Gf.Quatd``."""
    i = q.imaginary
    return np.array((q.real, i[0], i[1], i[2]), dtype=np.float64)


def matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) (w, x, y, z), normalised first.
    The identity quaternion returns the read-only ``IDENTITY``."""
    q = np.asarray(q, dtype=np.float64)
    if q.ndim == 1:
        w, x, y, z = (float(c) for c in q)
        if x == 0.0 and y == 0.0 and z == 0.0:
            return IDENTITY
        n = math.sqrt(w * w + x * x + y * y + z * z)
        w, x, y, z = w / n, x / n, y / n, z / n
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def quaternion(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) (w, x, y, z), w >= 0, of rotation matrices (..., 3, 3)
    (Shepperd's method: the largest of w, x, y, z is found first, so no division loses precision)."""
    m = np.asarray(m, dtype=np.float64)
    if m.ndim == 2:
        return _quaternion_one(m)
    flat = m.reshape(-1, 3, 3)
    d0, d1, d2 = flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]
    # 4 x^2 = 1 + 2 m00 - tr etc.: the largest candidate picks the stable formula
    cand = np.stack([d0 + d1 + d2, d0 - d1 - d2, d1 - d0 - d2, d2 - d0 - d1], axis=1)
    k = np.argmax(cand, axis=1)
    s = 2.0 * np.sqrt(np.maximum(1.0 + cand[np.arange(len(k)), k], 0.0))
    q = np.empty((len(flat), 4))
    m21, m12 = flat[:, 2, 1], flat[:, 1, 2]
    m02, m20 = flat[:, 0, 2], flat[:, 2, 0]
    m10, m01 = flat[:, 1, 0], flat[:, 0, 1]
    for case, (qw, qx, qy, qz) in enumerate((
        (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s),
        ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s),
        ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s),
        ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s),
    )):
        sel = k == case
        q[sel] = np.stack([qw, qx, qy, qz], axis=1)[sel]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1.0
    return q.reshape(m.shape[:-2] + (4,))


def _quaternion_one(m: np.ndarray) -> np.ndarray:
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m.tolist()
    t = m00 + m11 + m22
    if t > 0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = [0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s]
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        q = [(m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s]
    elif m11 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m11 - m00 - m22, 0.0))
        q = [(m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s]
    else:
        s = 2.0 * math.sqrt(max(1.0 + m22 - m00 - m11, 0.0))
        q = [(m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s]
    n = math.sqrt(sum(c * c for c in q))
    sign = -1.0 if q[0] < 0 else 1.0
    return np.array([sign * c / n for c in q])


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a * b (..., 4), (w, x, y, z): the rotation b first, then a."""
    a, b = np.broadcast_arrays(np.asarray(a, np.float64), np.asarray(b, np.float64))
    aw, ax, ay, az = (a[..., i] for i in range(4))
    bw, bx, by, bz = (b[..., i] for i in range(4))
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation taking unit vector ``a`` (3,) to unit vector ``b`` (3,)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(a @ b)
    if c < -1.0 + 1e-12:  # opposite: half a turn about any axis normal to a
        axis = np.cross(a, np.eye(3)[np.argmin(np.abs(a))])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)
