"""Fracture levels: the shards (leaves) grouped into chunks, level by level, and each bond's level.

Level 1 is the coarsest: about ``chunks`` pieces; level ``L`` is the leaves themselves. Chunks are
made by clustering the fine fracture, never by cutting again, so a chunk is exactly the union of its
leaves (shared float32 vertices, exact volumes, the leaf bond table unchanged). At each level, the
leaves of every chunk of the level above are split among seed leaves spread by farthest-point
sampling (the first drawn by ``seed``), each leaf joining the seed nearest to it along the bond
graph (shortest paths between leaf centroids, ``scipy.sparse.csgraph.dijkstra``): every chunk is
connected through bonds, and a chunk never straddles two chunks of a coarser level.

A bond's level is the coarsest level whose chunks it joins: a bond between two level-1 chunks is a
level-1 bond, one inside a level-1 chunk between two of its level-2 chunks a level-2 bond, and one
inside the finest chunks a level-``L`` bond. Each level's bonds break at that level's strength.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

MAX_LEVELS = 8  #: most levels one build makes


def default_chunks(n: int, levels: int) -> int:
    """Level 1's chunk count when none is given: n^(1/levels), rounded, at least 2 (20 of 400
    leaves at two levels, 10 of 1 000 at three)."""
    return max(2, int(round(n ** (1.0 / levels))))


def level_counts(n: int, levels: int, chunks: int) -> list:
    """The chunk count of each level 1 .. levels - 1 (the last level is the n leaves): ``chunks``
    at level 1, then growing geometrically towards n."""
    if levels == 2:
        return [chunks]
    ratio = (n / chunks) ** (1.0 / (levels - 1))
    counts = [chunks]
    for level in range(1, levels - 1):
        counts.append(max(counts[-1] + 1, int(round(chunks * ratio ** level))))
    if counts[-1] >= n:
        raise InputError(f"--levels {levels} with --chunks {chunks}: {n} shards are too few for "
                         f"{levels - 1} levels of chunks (each level needs more pieces than the one above)")
    return counts


@dataclass(frozen=True)
class Levels:
    """The chunk tree of a fracture of n leaves with b bonds, L levels.

    chunk_of_leaf: (L - 1, n) int64: the chunk each leaf is in at levels 1 .. L - 1 (chunks of level
    l numbered 0 .. counts[l - 1] - 1, in the order of their first leaf); bond_level: (b,) int64 in
    1 .. L, each bond's level."""

    chunk_of_leaf: np.ndarray
    bond_level: np.ndarray

    @property
    def count(self) -> int:
        """L, the number of levels (leaves included)."""
        return len(self.chunk_of_leaf) + 1

    @property
    def chunks(self) -> np.ndarray:
        """(n,) the level-1 chunk of each leaf."""
        return self.chunk_of_leaf[0]

    def members(self, chunk: int) -> np.ndarray:
        """The leaves of level-1 chunk ``chunk``, in order."""
        return np.flatnonzero(self.chunks == chunk)


def chunk_levels(centroids: np.ndarray, pairs: np.ndarray, levels: int, chunks: int, seed: int) -> Levels:
    """The ``Levels`` of n leaves with centroids (n, 3) bonded by pairs (b, 2), clustered into
    ``levels`` levels with ``chunks`` chunks at level 1 (see the module notes); seed: draws each
    level's first seed leaf. Deterministic."""
    n = len(centroids)
    counts = level_counts(n, levels, chunks)
    if chunks >= n:
        raise InputError(f"--chunks {chunks}: must be fewer than the {n} shards")
    graph = _bond_graph(centroids, pairs)
    rng = np.random.default_rng([seed, 0x1E7E15])
    labels = []
    parent = np.zeros(n, np.int64)
    for count in counts:
        parent = _split_chunks(centroids, graph, parent, count, rng)
        labels.append(parent)
    chunk_of_leaf = np.stack(labels) if labels else np.zeros((0, n), np.int64)
    return Levels(chunk_of_leaf, bond_levels(chunk_of_leaf, pairs))


def bond_levels(chunk_of_leaf: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(b,) the level of each bond: the first level whose chunks differ at its two leaves (L where
    none do). chunk_of_leaf: (L - 1, n); pairs: (b, 2)."""
    levels = len(chunk_of_leaf) + 1
    out = np.full(len(pairs), levels, np.int64)
    for level in range(levels - 1, 0, -1):
        row = chunk_of_leaf[level - 1]
        out[row[pairs[:, 0]] != row[pairs[:, 1]]] = level
    return out


def _bond_graph(centroids: np.ndarray, pairs: np.ndarray):
    """The bond graph as a symmetric sparse matrix (n, n), weights the distance between the two
    leaves' centroids (a hair above 0 for coincident ones, which a sparse matrix would drop)."""
    from scipy.sparse import coo_matrix

    n = len(centroids)
    d = np.linalg.norm(centroids[pairs[:, 0]] - centroids[pairs[:, 1]], axis=1)
    d = np.maximum(d, 1e-12 * (1.0 + float(np.ptp(centroids, axis=0).max(initial=0.0))))
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]])
    cols = np.concatenate([pairs[:, 1], pairs[:, 0]])
    return coo_matrix((np.concatenate([d, d]), (rows, cols)), shape=(n, n)).tocsr()


def _split_chunks(centroids: np.ndarray, graph, parent: np.ndarray, count: int, rng) -> np.ndarray:
    """(n,) new chunk labels: each chunk of ``parent`` (n,) split into pieces of it, ``count`` in all
    (shared out by leaf count, at least one each), every piece connected within its parent chunk,
    numbered by their first leaf."""
    from scipy.sparse.csgraph import dijkstra

    groups = _connected_groups(graph, parent)
    sizes = np.bincount(groups)
    share = _apportion(sizes, count)
    label = np.empty(len(parent), np.int64)
    next_label = 0
    for g in range(len(sizes)):
        members = np.flatnonzero(groups == g)
        sub = graph[members][:, members]
        seeds = _farthest_seeds(centroids[members], sub, share[g], rng)
        _, _, source = dijkstra(sub, directed=False, indices=seeds, min_only=True, return_predecessors=True)
        rank = {int(s): k for k, s in enumerate(seeds)}
        label[members] = next_label + np.array([rank[int(s)] for s in source], np.int64)
        next_label += len(seeds)
    _, first, inverse = np.unique(label, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))  # chunks numbered by their first leaf
    return order[inverse].astype(np.int64)


def _connected_groups(graph, parent: np.ndarray) -> np.ndarray:
    """(n,) the connected components of the bond graph within each chunk of ``parent``: a chunk
    whose leaves touch through no bond (two bodies of one source) is split where it falls apart."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rows, cols = graph.nonzero()
    same = parent[rows] == parent[cols]
    inside = coo_matrix((np.ones(int(same.sum())), (rows[same], cols[same])), shape=graph.shape)
    _, groups = connected_components(inside, directed=False)
    return groups


def _apportion(sizes: np.ndarray, count: int) -> np.ndarray:
    """(g,) how many pieces each of g groups of ``sizes`` leaves splits into: ``count`` in all as
    near proportional to size as whole numbers go (largest remainders), at least one and at most
    its size each."""
    g = len(sizes)
    count = min(max(count, g), int(sizes.sum()))
    ideal = sizes * (count / sizes.sum())
    share = np.clip(np.floor(ideal).astype(np.int64), 1, sizes)
    while share.sum() < count:
        room = np.flatnonzero(share < sizes)
        k = room[np.argmax((ideal - share)[room])]
        share[k] += 1
    while share.sum() > count:
        room = np.flatnonzero(share > 1)
        k = room[np.argmin((ideal - share)[room])]
        share[k] -= 1
    return share


def _farthest_seeds(points: np.ndarray, graph, k: int, rng) -> np.ndarray:
    """k seed leaves among m points (m, 3): the first drawn by ``rng``, each next the leaf farthest
    along the bond graph from those chosen (ties: the lowest index)."""
    from scipy.sparse.csgraph import dijkstra

    m = len(points)
    seeds = [int(rng.integers(m))]
    if k == 1:
        return np.array(seeds)
    nearest = dijkstra(graph, directed=False, indices=seeds[0])
    for _ in range(k - 1):
        far = np.where(np.isfinite(nearest), nearest, -1.0)
        nxt = int(np.argmax(far))
        if far[nxt] <= 0:
            break
        seeds.append(nxt)
        nearest = np.minimum(nearest, dijkstra(graph, directed=False, indices=nxt))
    return np.array(seeds)


def chunk_bonds(fr, bonds, levels: Levels):
    """The level-1 chunks' bonds (``bonds.Bonds``, stage units): one per pair of chunks that leaf
    bonds join, its section the chunks' whole shared interface read as one section (every shared
    leaf face between them, ``bonds.shared_faces`` of the chunks as merged shards), its length the
    distance between the chunks' centres of mass. fr: the planar fracture the leaf ``bonds`` are of."""
    from .bonds import Bonds, shared_faces
    from .merge import MergedFracture

    chunk = levels.chunks
    count = int(chunk.max()) + 1
    faces = shared_faces(MergedFracture(fr, chunk))
    a, b = chunk[bonds.pairs[:, 0]], chunk[bonds.pairs[:, 1]]
    bonded = np.unique(np.sort(np.stack([a, b], 1)[a != b], axis=1), axis=0)
    key = faces["pairs"][:, 0] * count + faces["pairs"][:, 1]
    keep = np.isin(key, bonded[:, 0] * count + bonded[:, 1])
    volume = np.asarray(fr.volumes, np.float64)
    total = np.bincount(chunk, volume, minlength=count)
    centre = np.stack([np.bincount(chunk, volume * fr.centers_of_mass[:, k], minlength=count) for k in range(3)], 1)
    centre /= total[:, None]
    pairs = faces["pairs"][keep]
    length = np.linalg.norm(centre[pairs[:, 1]] - centre[pairs[:, 0]], axis=1)
    return Bonds(pairs, faces["area"][keep], faces["centroid"][keep], faces["normal"][keep], faces["axis"][keep],
                 faces["second_moments"][keep], faces["section_moduli"][keep], faces["diagonal_moduli"][keep],
                 length, 0, 0.0)
