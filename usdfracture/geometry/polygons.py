"""Polygons in CSR form and the small array helpers every module uses (a leaf: imports only numpy
and ``threads``).

A set of polygons is ``offsets`` (f + 1,) int64 and ``vertex_ids`` (offsets[-1],) int64: polygon k
uses ``vertex_ids[offsets[k]:offsets[k + 1]]``, counter-clockwise seen from the side its normal
points to. A "slot" is one position in ``vertex_ids`` (one corner of one polygon). Coordinates are
(n, 3) float64 arrays.
"""
from __future__ import annotations

import numpy as np

from .threads import map_ranges, polygon_ranges


def offsets_of(sizes) -> np.ndarray:
    """(k + 1,) int64 CSR offsets of groups with the given sizes (k,)."""
    out = np.zeros(len(sizes) + 1, dtype=np.int64)
    np.cumsum(sizes, out=out[1:])
    return out


def group_starts(sorted_keys: np.ndarray) -> np.ndarray:
    """Indices where a new run of equal values begins in a sorted array."""
    change = np.empty(len(sorted_keys), bool)
    change[:1] = True
    np.not_equal(sorted_keys[1:], sorted_keys[:-1], out=change[1:])
    return np.flatnonzero(change)


def sort_with_index(key: np.ndarray, index: np.ndarray, *, stable: bool = True):
    """(sorted keys, index reordered alike) for non-negative int64 keys; equal keys keep index order
    (with ``stable=False`` they may not where key and index do not fit one int64).

    Packs key and index into one int64 when they fit: ``np.sort`` of int64 is several times faster
    than ``np.argsort`` (a SIMD sort)."""
    kbits = int(key.max()).bit_length() if len(key) else 0
    ibits = int(index.max()).bit_length() if len(index) else 0
    if kbits + ibits <= 62:
        packed = np.sort((key << ibits) | index)
        return packed >> ibits, packed & ((1 << ibits) - 1)
    order = np.argsort(key, kind="stable" if stable else "quicksort")
    return key[order], index[order]


def rows(a: np.ndarray, idx) -> np.ndarray:
    """``a[idx]`` for an (n, k) array: ``np.take`` along axis 0, several times faster than fancy indexing."""
    return np.take(a, idx, axis=0)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis of (..., 3) arrays, broadcast (``np.cross`` spends most of a call on
    axis handling, which dominates on small arrays)."""
    if a.shape == b.shape and a.ndim == 2:
        out = np.empty_like(a, dtype=np.result_type(a, b))
        out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
        out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
        out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        return out
    a, b = np.broadcast_arrays(a, b)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (n, k) arrays: (n,)."""
    return np.einsum("ij,ij->i", a, b)


def polygon_of_slot(offsets: np.ndarray) -> np.ndarray:
    """(m,) the polygon each slot belongs to."""
    return np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))


def next_in_polygon(offsets: np.ndarray) -> np.ndarray:
    """(m,) the slot of the next corner of the same polygon (the last corner's next is the first)."""
    nxt = np.arange(1, int(offsets[-1]) + 1)
    nxt[offsets[1:] - 1] = offsets[:-1]
    return nxt


def vector_areas(vertices: np.ndarray, offsets: np.ndarray, vertex_ids: np.ndarray) -> np.ndarray:
    """(f, 3) vector area of each polygon (unit normal times area), fanned from its first corner:
    exact for planar polygons, and what the fan triangles add up to for the others. Computed in
    cache-sized pieces (``threads``)."""
    if len(offsets) <= 1:
        return np.zeros((0, 3))
    vt = np.ascontiguousarray(vertices.T)

    def piece(f0: int, f1: int) -> np.ndarray:
        return _vector_areas(vt, offsets[f0 : f1 + 1] - offsets[f0], vertex_ids[offsets[f0] : offsets[f1]])

    return np.concatenate(map_ranges(piece, polygon_ranges(offsets, 32_768)))


def _vector_areas(vt: np.ndarray, offsets: np.ndarray, vertex_ids: np.ndarray) -> np.ndarray:
    """``vector_areas`` from coordinate rows vt (3, nv): the cross products are then six
    contiguous products."""
    sizes = np.diff(offsets)
    pts = np.take(vt, vertex_ids, axis=1)
    p0 = np.repeat(np.take(pts, offsets[:-1], axis=1), sizes, axis=1)
    a = pts - p0
    b = np.take(pts, next_in_polygon(offsets), axis=1) - p0
    c = np.empty_like(a)
    np.subtract(a[1] * b[2], a[2] * b[1], out=c[0])
    np.subtract(a[2] * b[0], a[0] * b[2], out=c[1])
    np.subtract(a[0] * b[1], a[1] * b[0], out=c[2])
    return 0.5 * np.add.reduceat(c, offsets[:-1], axis=1).T


def unit_normals(vertices: np.ndarray, offsets: np.ndarray, vertex_ids: np.ndarray) -> np.ndarray:
    """(f, 3) unit normal of each polygon (from its vector area)."""
    area = vector_areas(vertices, offsets, vertex_ids)
    return area / np.linalg.norm(area, axis=1)[:, None]


def perimeters(vertices: np.ndarray, offsets: np.ndarray, vertex_ids: np.ndarray) -> np.ndarray:
    """(f,) perimeter of each polygon."""
    length = np.linalg.norm(vertices[vertex_ids[next_in_polygon(offsets)]] - vertices[vertex_ids], axis=1)
    return np.bincount(polygon_of_slot(offsets), length, minlength=len(offsets) - 1)


def fan_triangles(offsets: np.ndarray, vertex_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangulation of convex polygons: (triangles (t, 3) int, polygon (t,) int), triangle
    (v0, vi, vi+1) of each polygon in order. Use ``triangulate`` for polygons that may be concave."""
    sizes = np.diff(offsets)
    n_tri = np.maximum(sizes - 2, 0)
    face = np.repeat(np.arange(len(sizes)), n_tri)
    first = offsets[:-1][face]
    local = np.arange(len(face)) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri) + 1
    tris = np.stack([vertex_ids[first], vertex_ids[first + local], vertex_ids[first + local + 1]], axis=1)
    return tris, face


def fan_triangles_of_counts(counts, indices) -> tuple[np.ndarray, np.ndarray]:
    """``fan_triangles`` of a USD-style polygon list: ``faceVertexCounts`` (f,), ``faceVertexIndices`` (m,)."""
    return fan_triangles(offsets_of(np.asarray(counts, dtype=np.int64)), np.asarray(indices, dtype=np.int64))


def triangulate(points: np.ndarray, counts, indices) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of polygons that may be concave (a USD ``Mesh``'s faces): (triangles (t, 3) into
    ``points`` (n, 3), polygon (t,)), in polygon order, each wound as its polygon.

    Convex polygons are fanned; a polygon with a reflex corner is ear-clipped in its own plane (the
    plane of its vector area), which is right for any simple polygon. A fan would cover the wrong
    area there: an L-shaped cap fanned from a reflex corner adds a triangle outside the polygon.
    """
    counts = np.asarray(counts, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    offsets = offsets_of(counts)
    tris, face = fan_triangles(offsets, indices)
    concave = np.flatnonzero((counts > 3) & ~_convex_polygons(points, offsets, indices))
    if not len(concave):
        return tris, face
    normals = vector_areas(points, offsets, indices)
    replaced = np.zeros(len(counts), bool)
    replaced[concave] = True
    parts = [(tris[~replaced[face]], face[~replaced[face]])]
    for f in concave.tolist():
        ring = indices[offsets[f] : offsets[f + 1]]
        ears = _ear_clip(points[ring], normals[f])
        parts.append((ring[ears], np.full(len(ears), f)))
    tris = np.concatenate([p[0] for p in parts]).reshape(-1, 3)
    face = np.concatenate([p[1] for p in parts])
    order = np.argsort(face, kind="stable")
    return tris[order], face[order]


def _convex_polygons(points, offsets, indices) -> np.ndarray:
    """(f,) bool: every corner of the polygon turns the same way as its vector area (no reflex corner)."""
    normal = vector_areas(points, offsets, indices)
    nxt = next_in_polygon(offsets)
    prev = np.empty_like(nxt)
    prev[nxt] = np.arange(len(nxt))
    p = points[indices]
    turn = cross(p - p[prev], p[nxt] - p)
    sign = dot(turn, normal[polygon_of_slot(offsets)])
    scale = np.linalg.norm(normal, axis=1)[polygon_of_slot(offsets)]
    reflex = sign < -1e-12 * scale
    return np.bincount(polygon_of_slot(offsets), reflex, minlength=len(offsets) - 1) == 0


def _ear_clip(ring: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(k - 2, 3) local triangles of a simple polygon ``ring`` (k, 3) wound about ``normal``."""
    n = normal / np.linalg.norm(normal)
    u = np.cross(n, np.eye(3)[np.argmin(np.abs(n))])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    xy = np.stack([ring @ u, ring @ v], axis=1)
    left = list(range(len(ring)))
    out = []

    def area2(a, b, c):
        return (xy[b, 0] - xy[a, 0]) * (xy[c, 1] - xy[a, 1]) - (xy[c, 0] - xy[a, 0]) * (xy[b, 1] - xy[a, 1])

    guard = 0
    while len(left) > 3 and guard < 10 * len(ring) ** 2:
        guard += 1
        k = len(left)
        for i in range(k):
            a, b, c = left[i - 1], left[i], left[(i + 1) % k]
            if area2(a, b, c) <= 0:
                continue  # reflex or flat corner: not an ear
            inside = False
            for q in left:
                if q in (a, b, c):
                    continue
                if area2(a, b, q) >= 0 and area2(b, c, q) >= 0 and area2(c, a, q) >= 0:
                    inside = True
                    break
            if not inside:
                out.append((a, b, c))
                del left[i]
                break
        else:  # no ear: degenerate (self-touching) polygon; fan what is left
            break
    for i in range(1, len(left) - 1):
        out.append((left[0], left[i], left[i + 1]))
    return np.array(out, dtype=np.int64).reshape(-1, 3)


def connected_labels(n: int, pairs: np.ndarray) -> tuple[int, np.ndarray]:
    """(count, labels (n,)): connected components of n nodes joined by ``pairs`` (p, 2); labels are
    numbered in order of each component's lowest node.

    Numpy only (SciPy's graph module costs a third of a second to import, more than a small build's
    work): each round hooks every root that an edge joins to another to the smallest root it meets,
    then points every node at its root; rounds end when no edge joins two roots. Pointers only go to
    lower nodes, so each component's root is its lowest node."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    root = np.arange(n, dtype=np.int64)
    a, b = pairs[:, 0], pairs[:, 1]
    while len(a):
        root_a, root_b = root[a], root[b]
        joins = root_a != root_b
        if not joins.any():
            break
        a, b, root_a, root_b = a[joins], b[joins], root_a[joins], root_b[joins]
        np.minimum.at(root, np.maximum(root_a, root_b), np.minimum(root_a, root_b))
        while True:
            up = root[root]
            if np.array_equal(up, root):
                break
            root = up
    is_root = root == np.arange(n)
    return int(is_root.sum()), (np.cumsum(is_root) - 1)[root]
