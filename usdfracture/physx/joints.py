"""Which fixed joints PhysX has broken, inferred from the bodies' poses.

ovphysx 0.7 reports no broken joints (no flag, no event; the joint count stays), so a break is
inferred from what a broken joint does: its two bodies stop holding the joint's frame together.
The rule: a joint counts as broken from the first read where its two frames (``localPos0/localRot0``
on body0, ``localPos1/localRot1`` on body1, placed by the bodies' poses) are more than
``BREAK_DISTANCE_PER_M`` x the asset's size apart, or turned more than ``BREAK_ANGLE_DEG`` from each
other; it stays counted (a broken PhysX joint never holds again, even where two pieces happen to
line up later). An intact PhysX joint is a stiff constraint: it stays within a fraction of a
millimetre on a 1 m asset at rest (``verify`` reports the widest opening of an intact joint standing).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import rotations
from ..geometry.polygons import connected_labels

BREAK_DISTANCE_PER_M = 0.01  #: a joint whose frames are this far apart, x the asset's size, is broken
BREAK_ANGLE_DEG = 2.0  #: or whose frames are turned this far apart


@dataclass(frozen=True)
class JointFrames:
    """The enabled fixed joints between two dynamic bodies, as ``k`` rows.

    paths (k,) joint prim paths; body0, body1 (k,) int indices into ``bodies`` (prim paths);
    pos0, pos1 (k, 3) m: each joint frame's origin in its body's frame (scaled to metres);
    rot0, rot1 (k, 4) w, x, y, z: each frame's rotation in its body's frame.
    """

    paths: tuple
    bodies: tuple
    body0: np.ndarray
    body1: np.ndarray
    pos0: np.ndarray
    pos1: np.ndarray
    rot0: np.ndarray
    rot1: np.ndarray

    def __len__(self) -> int:
        return len(self.paths)


def joint_frames(stage, bodies: list, mpu: float) -> JointFrames:
    """The ``JointFrames`` of every enabled PhysicsFixedJoint between two of ``bodies`` (dynamic
    rigid-body prim paths), read with OpenUSD's physics parser."""
    from ..bullet.parse import parse_stage

    index = {p: i for i, p in enumerate(bodies)}
    rows = []
    for path, desc in parse_stage(stage).get("FixedJoint", []):
        a, b = index.get(str(desc.body0)), index.get(str(desc.body1))
        if desc.jointEnabled and a is not None and b is not None and a != b:
            rows.append((path, a, b, np.array(desc.localPose0Position, float) * mpu,
                         np.array(desc.localPose1Position, float) * mpu,
                         rotations.from_gf(desc.localPose0Orientation), rotations.from_gf(desc.localPose1Orientation)))
    rows.sort(key=lambda r: r[0])
    cols = list(zip(*rows)) if rows else [()] * 7
    return JointFrames(tuple(cols[0]), tuple(bodies), np.array(cols[1], int), np.array(cols[2], int),
                       np.array(cols[3], float).reshape(-1, 3), np.array(cols[4], float).reshape(-1, 3),
                       np.array(cols[5], float).reshape(-1, 4), np.array(cols[6], float).reshape(-1, 4))


def openings(frames: JointFrames, positions: np.ndarray, orientations: np.ndarray):
    """(distance (k,) m, angle (k,) rad) between each joint's two frames, the bodies at
    ``positions`` (n, 3) m and ``orientations`` (n, 4) wxyz, rows in ``frames.bodies`` order."""
    if not len(frames):
        return np.zeros(0), np.zeros(0)
    q = np.asarray(orientations, float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    r = rotations.matrix(q)
    p0 = positions[frames.body0] + np.einsum("kij,kj->ki", r[frames.body0], frames.pos0)
    p1 = positions[frames.body1] + np.einsum("kij,kj->ki", r[frames.body1], frames.pos1)
    q0 = rotations.multiply(q[frames.body0], frames.rot0)
    q1 = rotations.multiply(q[frames.body1], frames.rot1)
    dot = np.abs(np.sum(q0 * q1, axis=1)) / (np.linalg.norm(q0, axis=1) * np.linalg.norm(q1, axis=1))
    return np.linalg.norm(p1 - p0, axis=1), 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


class BreakWatch:
    """Latched break inference over a run: ``update`` after a read, ``broken`` the joints counted
    broken so far (bool (k,)), ``largest_intact`` the widest opening (m) of a joint still intact."""

    def __init__(self, frames: JointFrames, size_m: float):
        self.frames = frames
        self.distance = BREAK_DISTANCE_PER_M * size_m
        self.angle = math.radians(BREAK_ANGLE_DEG)
        self.broken = np.zeros(len(frames), bool)
        self.largest_intact = 0.0

    def update(self, positions: np.ndarray, orientations: np.ndarray) -> int:
        """Count breaks at this pose; returns how many joints are broken so far."""
        d, a = openings(self.frames, positions, orientations)
        self.broken |= (d > self.distance) | (a > self.angle)
        if len(d) and not self.broken.all():
            self.largest_intact = max(self.largest_intact, float(d[~self.broken].max()))
        return int(self.broken.sum())

    def pieces(self) -> int:
        """How many pieces the bodies form, joined by the joints not (yet) counted broken."""
        live = ~self.broken
        edges = np.stack([self.frames.body0[live], self.frames.body1[live]], axis=1)
        return int(connected_labels(len(self.frames.bodies), edges.reshape(-1, 2))[0])
