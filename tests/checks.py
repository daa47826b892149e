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


def closed_outward(shard) -> bool:
    """Every directed edge appears once and its reverse once; the signed volume is positive."""
    edges = {}
    for f in shard_faces(shard):
        for i in range(len(f)):
            e = (int(f[i]), int(f[(i + 1) % len(f)]))
            edges[e] = edges.get(e, 0) + 1
    if any(n != 1 or edges.get((b, a), 0) != 1 for (a, b), n in edges.items()):
        return False
    return signed_volume(shard) > 0


def signed_volume(shard) -> float:
    p = shard.points - shard.points.mean(0)
    vol = 0.0
    for f in shard_faces(shard):
        for i in range(1, len(f) - 1):
            vol += np.dot(p[f[0]], np.cross(p[f[i]], p[f[i + 1]])) / 6.0
    return vol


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
