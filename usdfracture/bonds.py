"""Bonds (glue): one per pair of shards that share a cut face, with the face's area, centroid and
normal, and the loads that break it.

A bond's break force is ``strength * area`` (the tensile strength of the material over the shared
face); its break torque ``strength * area * width``, that force as a couple across ``width``, the
typical bond width (square root of the median bond area). Faces far smaller than the typical
shared face are slivers: a pair whose shared face is below ``MIN_AREA_FRACTION`` of the median
bond area is not bonded on its own, unless that would leave one of its shards with no bond at all
(then its largest face is kept).

Why these choices (measured on glued cubes standing on the ground, PyBullet): the joint network is
statically indeterminate and the solver hands forces and moments to the redundant joints in its
own way, so small faces see loads far above their share. 50 shards under their own weight at
1e5 Pa: with a 1 % cut-off and the elastic capacity of the face itself (strength * area**1.5 / 6)
41 of 219 bonds were over their torque limit; with a 20 % cut-off and the couple across the face
(strength * area**1.5), 3 of 185, still 3 at 8x the solver iterations. 200 shards at 3e5 Pa: one
small bond at 1.8x its own-width torque limit, converged; the typical width leaves none.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .polygons import cross, rows
from .shards import Fracture

MIN_AREA_FRACTION = 0.2  #: shared faces below this fraction of the median bond area are slivers
DEFAULT_STRENGTH_PA = 3.0e5  #: bond strength (Pa) when none is given; see the glue benchmark


@dataclass(frozen=True)
class Bonds:
    """Bonds between shards (stage units).

    pairs: (b, 2) int64 shard indices, ``pairs[:, 0] < pairs[:, 1]``, sorted.
    area: (b,) shared face area; centroid: (b, 3) its centroid; normal: (b, 3) unit normal from
    the first shard to the second.
    slivers: pairs that share a face but were left unbonded (below ``min_area``).
    width: the typical bond width, sqrt of the median area: the lever of the break torque.
    """

    pairs: np.ndarray
    area: np.ndarray
    centroid: np.ndarray
    normal: np.ndarray
    slivers: int
    min_area: float
    width: float

    def __len__(self) -> int:
        return len(self.pairs)

    def break_force(self, strength: float) -> np.ndarray:
        """(b,) force (stage units of force when ``strength`` is in stage units of pressure)."""
        return strength * self.area

    def break_torque(self, strength: float) -> np.ndarray:
        """(b,) torque (stage units): the break force as a couple across the typical bond width."""
        return strength * self.area * self.width


def shared_faces(fr: Fracture):
    """(pairs (p, 2), area (p,), centroid (p, 3), normal (p, 3)) of every pair of shards that share
    a cut face, seen from the lower-numbered shard."""
    faces = fr.faces
    lower = np.flatnonzero(faces.neighbor > faces.shard)
    tris, tri_inc = faces.triangles()
    keep = np.isin(tri_inc, lower)
    tris, tri_inc = tris[keep], tri_inc[keep]
    v = fr.vertices
    a, b, c = rows(v, tris[:, 0]), rows(v, tris[:, 1]), rows(v, tris[:, 2])
    area_vec = 0.5 * cross(b - a, c - a)  # (t, 3), outward for the lower shard
    tri_area = np.linalg.norm(area_vec, axis=1)
    key = faces.shard[tri_inc] * len(fr) + faces.neighbor[tri_inc]
    pair_key, pair_of_tri = np.unique(key, return_inverse=True)
    sums = lambda w: np.stack([np.bincount(pair_of_tri, w[:, k], minlength=len(pair_key))  # noqa: E731
                               for k in range(w.shape[1])], axis=1)
    vec = sums(area_vec)
    area = np.bincount(pair_of_tri, tri_area, minlength=len(pair_key))
    centroid = sums((a + b + c) / 3.0 * tri_area[:, None]) / area[:, None]
    normal = vec / np.linalg.norm(vec, axis=1)[:, None]
    pairs = np.stack([pair_key // len(fr), pair_key % len(fr)], axis=1)
    return pairs, area, centroid, normal


def find_bonds(fr: Fracture, *, min_area_fraction: float = MIN_AREA_FRACTION) -> Bonds:
    """The bonds of a fracture: shared faces, slivers dropped (see the module notes)."""
    pairs, area, centroid, normal = shared_faces(fr)
    if len(pairs) == 0:
        empty = np.zeros((0, 3))
        return Bonds(np.zeros((0, 2), np.int64), np.zeros(0), empty, empty, 0, 0.0, 0.0)
    median = float(np.median(area))
    min_area = min_area_fraction * median
    keep = area >= min_area
    # a shard whose faces are all slivers keeps its largest one
    for shard in np.setdiff1d(np.unique(pairs), np.unique(pairs[keep])):
        mine = np.flatnonzero((pairs == shard).any(axis=1))
        keep[mine[np.argmax(area[mine])]] = True
    return Bonds(pairs[keep], area[keep], centroid[keep], normal[keep], int((~keep).sum()), min_area,
                 float(np.sqrt(median)))
