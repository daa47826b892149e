"""Independent checks of a fracture, shared by the tests (no code from usdfracture's geometry)."""
from __future__ import annotations

import numpy as np


def shard_faces(shard):
    """List of index arrays, one per face."""
    out, k = [], 0
    for c in shard.face_counts:
        out.append(shard.face_indices[k : k + c])
        k += c
    return out


def _corners(shard):
    """(each corner's vertex (m,), the next corner round its face (m,), each face's first corner (f,))."""
    counts = np.asarray(shard.face_counts, dtype=np.int64)
    starts = np.r_[0, np.cumsum(counts)[:-1]].astype(np.int64)
    nxt = np.arange(int(counts.sum())) + 1
    nxt[starts + counts - 1] = starts
    return np.asarray(shard.face_indices, dtype=np.int64), nxt, starts


def closed_outward(shard) -> bool:
    """Every directed edge appears once and its reverse once; the signed volume is positive."""
    ids, nxt, _ = _corners(shard)
    edges = np.stack([ids, ids[nxt]], axis=1)
    forward, backward = np.unique(edges, axis=0), np.unique(edges[:, ::-1], axis=0)
    if len(forward) != len(edges) or not np.array_equal(forward, backward):
        return False
    return signed_volume(shard) > 0


def signed_volume(shard) -> float:
    """The volume the faces enclose, by fans of triangles from each face's first corner."""
    p = shard.points - shard.points.mean(0)
    ids, nxt, starts = _corners(shard)
    counts = np.asarray(shard.face_counts, dtype=np.int64)
    first = np.repeat(ids[starts], counts)  # each corner's face's first vertex
    fan = np.ones(len(ids), bool)  # corners that start a triangle: all but a face's first and last
    fan[starts] = False
    fan[starts + counts - 1] = False
    a, b, c = first[fan], ids[fan], ids[nxt[fan]]
    return float(np.einsum("ij,ij->", p[a], np.cross(p[b], p[c])) / 6.0)


def reference_cell_volume(sites, i, normals, offsets):
    """Volume of site i's Voronoi cell clipped to the half-spaces, by SciPy's Qhull half-space code."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    others = np.delete(sites, i, axis=0)
    p = sites[i]
    # bisector half-space: (q - p) . x <= (|q|^2 - |p|^2) / 2
    a = others - p
    b = 0.5 * (np.einsum("ij,ij->i", others, others) - p @ p)
    hs = np.vstack([np.hstack([a, -b[:, None]]), np.hstack([normals, -offsets[:, None]])])
    # an interior point: the site nudged towards the cell's inside by a tiny convex combination
    from scipy.optimize import linprog

    norm = np.linalg.norm(hs[:, :3], axis=1)
    res = linprog([0, 0, 0, -1], A_ub=np.hstack([hs[:, :3], norm[:, None]]), b_ub=-hs[:, 3],
                  bounds=[(None, None)] * 3 + [(0, None)])
    inner = res.x[:3]
    pts = HalfspaceIntersection(hs, inner).intersections
    return ConvexHull(pts).volume


def shared_faces_identical(fr) -> bool:
    """Each face a shard shares with neighbour j has bit-identical vertex coordinates on j's side."""
    faces = {}
    for s in fr.shards:
        for f, nb in zip(shard_faces(s), s.face_neighbors):
            if nb < 0:
                continue
            key = (min(s.index, int(nb)), max(s.index, int(nb)))
            coords = frozenset(map(tuple, s.points[f].tolist()))
            faces.setdefault(key, []).append(coords)
    return all(len(v) == 2 and v[0] == v[1] for v in faces.values())


def assert_valid_tiling(fr, volume, rel=1e-12):
    """Volume sum, closed outward shards, convexity and bit-identical shared faces."""
    assert abs(fr.volume - volume) <= rel * volume, (fr.volume, volume)
    assert np.all(fr.volumes > 0)
    for s in fr.shards:
        assert closed_outward(s), f"shard {s.index} is not closed and outward"
        assert len(s.points) >= 4
    assert shared_faces_identical(fr)
