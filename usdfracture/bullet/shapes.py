"""PyBullet shapes and frames shared by the loader and the cluster model: compounds of convex hulls,
continuous collision detection, quaternions, and the pose of a body carried by another."""
from __future__ import annotations

import os
import tempfile

import numpy as np

from .quiet import pybullet


def quat_xyzw(m: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix (3, 3) (Shepperd's method)."""
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    q = np.asarray(q)
    return q / np.linalg.norm(q)


def hull_compound(pb, hulls, client):
    """One PyBullet collision shape of several convex hulls ((k, 3) each, metres): PyBullet reads
    each object of an OBJ file as one hull of a compound."""
    from scipy.spatial import ConvexHull

    lines, base = [], 1
    for k, h in enumerate(hulls):
        hull = ConvexHull(h)
        keep = hull.vertices
        index = np.full(len(h), -1)
        index[keep] = np.arange(len(keep)) + base
        lines.append(f"o hull{k}")
        # plain Python numbers: formatting numpy scalars costs ~10x more (1.7 s for 1000 hulls)
        lines += ["v %.17g %.17g %.17g" % tuple(v) for v in h[keep].tolist()]
        lines += ["f %d %d %d" % tuple(f) for f in index[hull.simplices].tolist()]
        base += len(keep)
    with tempfile.TemporaryDirectory(prefix="usdfracture-") as folder:
        path = os.path.join(folder, "hulls.obj")
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")
        return pb.createCollisionShape(pb.GEOM_MESH, fileName=path, physicsClientId=client)


def set_ccd(pb, body_id: int, radius: float, client: int) -> None:
    """Continuous collision detection for a one-hull body: a swept sphere of ``radius`` (m; half its
    centre of mass's depth in the hull, ``Body.ccd_radius``; 0: none). A thin shard moves more than
    its thickness in a step at a few m/s (5 mm at 240 Hz: 1.2 m/s) and would pass through thin
    things; Bullet sweeps it only once it moves more than half the radius in a step. (PyBullet has
    no CCD for multibody bodies: compounds and jointed bodies go without, measured.)"""
    if radius > 0:
        pb.changeDynamics(body_id, -1, ccdSweptSphereRadius=radius, physicsClientId=client)


def carried_pose(client: int, body_id: int, offset):
    """World pose (position (3,) m, rotation matrix (3, 3)) of a frame at ``offset`` (position (3,),
    rotation (3, 3), or None: the body's own base frame) in PyBullet body ``body_id``'s base frame."""
    pb = pybullet()
    pos, orn = pb.getBasePositionAndOrientation(body_id, physicsClientId=client)
    pos, rot = np.asarray(pos), np.asarray(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
    if offset is None:
        return pos, rot
    return pos + rot @ offset[0], rot @ offset[1]
