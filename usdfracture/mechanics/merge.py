"""Merging small pieces into a neighbour (``--min-volume``), keeping the tiling exact.

Tiny shards next to big ones make mass ratios a rigid-body solver cannot hold (a few grams in the
corner of a tonne never stand, at any solver setting: docs/limits.md, PyBullet). A shard below
``min_fraction`` of the solid's volume joins the neighbour it shares the most face area with,
smallest first, until no piece is below it (or a piece has no neighbour left). A merged shard is
the union of its cells: its faces are theirs minus the ones between them, its mass properties
their sums, and its collision decomposition is exact: the convex cells themselves.
"""
from __future__ import annotations

import heapq
from functools import cached_property

import numpy as np

from .bonds import shared_face_areas
from ..errors import InputError
from ..geometry.shards import SOURCE_SURFACE, Fracture, ShardFaces


def merge_groups(volumes: np.ndarray, pairs: np.ndarray, area: np.ndarray, threshold: float) -> np.ndarray:
    """(n,) group label of each shard (labels ordered by each group's first shard).

    volumes: (n,) shard volumes; pairs (p, 2) / area (p,): shared faces. Repeatedly the smallest
    group below ``threshold`` joins the neighbouring group it shares the most area with."""
    n = len(volumes)
    parent = np.arange(n)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    volume = dict(enumerate(volumes.tolist()))
    touch: dict[int, dict[int, float]] = {i: {} for i in range(n)}
    for (a, b), ar in zip(pairs.tolist(), area.tolist()):
        touch[a][b] = touch[a].get(b, 0.0) + ar
        touch[b][a] = touch[b].get(a, 0.0) + ar
    heap = [(v, i) for i, v in volume.items() if v < threshold]
    heapq.heapify(heap)
    while heap:
        v, g = heapq.heappop(heap)
        if find(g) != g or volume[g] != v or not touch[g]:
            continue  # merged away, grown since, or isolated
        other = max(touch[g], key=lambda k: (touch[g][k], -k))
        # g joins other: sums of volume and shared areas
        parent[g] = other
        volume[other] += volume.pop(g)
        for k, ar in touch.pop(g).items():
            if k == other:
                continue
            touch[k].pop(g, None)
            touch[k][other] = touch[k].get(other, 0.0) + ar
            touch[other][k] = touch[other].get(k, 0.0) + ar
        touch[other].pop(g, None)
        if volume[other] < threshold:
            heapq.heappush(heap, (volume[other], other))
    roots = np.array([find(i) for i in range(n)])
    _, first = np.unique(roots, return_index=True)
    order = np.argsort(first)  # groups numbered by their first shard: deterministic
    label_of_root = {roots[first[k]]: rank for rank, k in enumerate(order)}
    return np.array([label_of_root[r] for r in roots], dtype=np.int64)


class MergedFracture(Fracture):
    """Shards of another ``Fracture`` merged in groups: shard ``g`` is the union of the original
    shards ``members(g)``; vertices, faces and sites are the original's."""

    def __init__(self, base: Fracture, group: np.ndarray):
        self.base = base
        self.group = group
        self._sites_of(base)
        self.vertices = base.vertices
        n_groups = int(group.max()) + 1
        first = np.full(n_groups, len(group))
        np.minimum.at(first, group, np.arange(len(group)))
        self.site_of_shard = base.site_of_shard[first]
        self._members = [np.flatnonzero(group == g) for g in range(n_groups)]

    def members(self, g: int) -> np.ndarray:
        """Indices of the original shards in merged shard ``g``."""
        return self._members[g]

    @cached_property
    def faces(self) -> ShardFaces:
        """The original faces minus the ones between members of one group, renumbered by group."""
        base = self.base.faces
        shard = self.group[base.shard]
        nb = base.neighbor
        nb_group = np.where(nb >= 0, self.group[np.maximum(nb, 0)], SOURCE_SURFACE)
        keep = np.flatnonzero((nb < 0) | (nb_group != shard))
        keep = keep[np.argsort(shard[keep], kind="stable")]
        return base.select(keep, shard[keep], nb_group[keep], len(self._members))

    @cached_property
    def convex(self) -> np.ndarray:
        """(n,) bool: single shards keep their own verdict; merged ones are tested on their stored
        points like any non-convex source's shards."""
        from ..geometry.clip import CONVEX_TOL, shard_is_convex

        out = np.empty(len(self._members), dtype=bool)
        stored = self.vertices.astype(np.float32).astype(np.float64)
        tol = CONVEX_TOL * self.solid.scale
        for g, m in enumerate(self._members):
            if len(m) == 1:
                out[g] = self.base.convex[m[0]]
                continue
            s = self.shards[g]
            out[g] = shard_is_convex(stored[s.global_vertex_ids], s.face_counts, s.face_indices, tol)
        return out

    def collision_hulls(self, i: int) -> list:
        """The merged shard's own hull when convex, else its original shards' hulls (exact)."""
        if self.convex[i]:
            return [self.shards[i].points]
        return [h for m in self._members[i] for h in self.base.collision_hulls(int(m))]


def merge_small(fr: Fracture, min_fraction: float) -> Fracture:
    """``fr`` with every shard below ``min_fraction`` of the solid's volume merged into a
    neighbour (see the module notes); ``fr`` itself when nothing is that small."""
    if isinstance(min_fraction, bool) or not np.isfinite(min_fraction) or not 0 <= min_fraction < 1:
        raise InputError(f"--min-volume must be a fraction in [0, 1), got {min_fraction!r}")
    threshold = min_fraction * float(fr.solid.volume)
    if min_fraction == 0 or fr.volumes.min() >= threshold:
        return fr
    pairs, area = shared_face_areas(fr)
    group = merge_groups(np.asarray(fr.volumes, dtype=np.float64), pairs, area, threshold)
    return MergedFracture(fr, group)
