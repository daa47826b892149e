"""Is a closed triangle mesh a solid? Surfaces that cross themselves, and bodies nested inside
bodies of the same orientation, enclose some space twice: their volume integral counts it twice
and their Voronoi shards overlap. Two tests, vectorised:

- ``crossing_triangles``: pairs of triangles that share no vertex and whose interiors cross
  (separating-axis test on the 11 axes of two triangles, candidate pairs from a k-d tree of their
  centroids);
- ``nesting_errors``: with no crossing, every region between surfaces has one winding number; it
  must be 1 just inside each body and 0 just outside (a box inside a box of the same winding is
  inside twice; a cavity, wound the other way, is fine).
"""
from __future__ import annotations

import numpy as np

from .polygons import cross, offsets_of


# the ray direction is tilted off +z by these slopes (x and y per unit z), so that rays from points
# on a regular grid do not run along mesh edges laid out on the same grid
_SHEAR = (0.0123456789, 0.00765432198)


def ray_winding(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(n,) int winding number of a closed outward mesh about each point: crossings of a ray from
    the point (upwards, slightly tilted) counted +1 where the ray leaves through a face, -1 where
    it enters; 1 inside, 0 outside.

    Vectorised: the triangles are bucketed on a 2D grid of the sheared x, y plane, and each point
    is tested against the triangles of its own grid cell only."""
    sx, sy = _SHEAR
    shear = lambda p: np.stack([p[:, 0] - sx * p[:, 2], p[:, 1] - sy * p[:, 2], p[:, 2]], axis=1)  # noqa: E731
    v = shear(np.asarray(vertices, dtype=np.float64))
    p = shear(points)
    tri = v[np.asarray(triangles)]  # (t, 3, 3)
    lo, hi = v[:, :2].min(axis=0), v[:, :2].max(axis=0)
    grid = int(np.clip(np.sqrt(len(tri) / 4.0), 1, 1024))
    cell = (hi - lo) / grid
    cell[cell <= 0] = 1.0
    cmin = np.clip(((tri[:, :, :2].min(axis=1) - lo) / cell).astype(np.int64), 0, grid - 1)
    cmax = np.clip(((tri[:, :, :2].max(axis=1) - lo) / cell).astype(np.int64), 0, grid - 1)
    # (triangle, cell) pairs, sorted by cell: the triangles of every grid cell
    span = (cmax - cmin + 1)
    per_tri = span[:, 0] * span[:, 1]
    t_of = np.repeat(np.arange(len(tri)), per_tri)
    k = np.arange(len(t_of)) - np.repeat(np.cumsum(per_tri) - per_tri, per_tri)
    cx = cmin[t_of, 0] + k % span[t_of, 0]
    cy = cmin[t_of, 1] + k // span[t_of, 0]
    key = cx * grid + cy
    order = np.argsort(key, kind="stable")
    t_sorted = t_of[order]
    starts = np.searchsorted(key[order], np.arange(grid * grid + 1))
    winding = np.zeros(len(p), dtype=np.int64)
    pc = np.floor((p[:, :2] - lo) / cell).astype(np.int64)
    ok = np.all((pc >= 0) & (pc < grid), axis=1)  # outside the grid: no triangle above or below
    pid = np.flatnonzero(ok)
    pk = pc[pid, 0] * grid + pc[pid, 1]
    n_cand = starts[pk + 1] - starts[pk]
    pair_p = np.repeat(pid, n_cand)
    first = np.repeat(starts[pk] - (np.cumsum(n_cand) - n_cand), n_cand)
    pair_t = t_sorted[first + np.arange(len(pair_p))]
    a, b, c = tri[pair_t, 0], tri[pair_t, 1], tri[pair_t, 2]
    q = p[pair_p]
    d = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])  # 2 x signed xy area
    w1 = ((q[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (q[:, 1] - a[:, 1]))
    w2 = ((b[:, 0] - a[:, 0]) * (q[:, 1] - a[:, 1]) - (q[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    with np.errstate(divide="ignore", invalid="ignore"):
        w1, w2 = w1 / d, w2 / d
        w0 = 1.0 - w1 - w2
        z = w0 * a[:, 2] + w1 * b[:, 2] + w2 * c[:, 2]
    hit = (d != 0) & (w0 >= 0) & (w1 >= 0) & (w2 >= 0) & (z > q[:, 2])
    np.add.at(winding, pair_p[hit], np.sign(d[hit]).astype(np.int64))  # d > 0: the face looks up
    return winding


def _candidate_pairs(tri: np.ndarray) -> np.ndarray:
    """(p, 2) pairs i < j of triangles (t, 3, 3) whose bounding boxes overlap: pairs of centroids
    closer than the sum of their triangles' radii (a k-d tree), the few triangles far larger than
    the typical one tested against all."""
    from scipy.spatial import cKDTree

    centre = tri.mean(axis=1)
    radius = np.linalg.norm(tri - centre[:, None], axis=2).max(axis=1)
    large = radius > 8.0 * np.median(radius)
    small = np.flatnonzero(~large)
    pairs = [np.zeros((0, 2), np.int64)]
    if len(small) > 1:
        found = cKDTree(centre[small]).query_pairs(2.0 * float(radius[small].max()), output_type="ndarray")
        pairs.append(small[found])
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    pairs += _large_pairs(lo, hi, large)
    pairs = np.concatenate(pairs)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    a, b = pairs[:, 0], pairs[:, 1]
    return pairs[np.all((lo[a] <= hi[b]) & (lo[b] <= hi[a]), axis=1)]


def _large_pairs(lo: np.ndarray, hi: np.ndarray, large: np.ndarray, owners: np.ndarray | None = None) -> list:
    """[(p, 2) pairs] of each ``large`` triangle with every triangle whose box (``lo``, ``hi`` (t, 3))
    overlaps its own (a pair of two large ones once; with ``owners`` (t, k), of one solid only)."""
    pairs = []
    for big in np.flatnonzero(large).tolist():
        touch = np.flatnonzero(np.all((lo <= hi[big]) & (hi >= lo[big]), axis=1))
        touch = touch[~large[touch] | (touch > big)]
        if owners is not None:
            same = (owners[touch][:, :, None] == owners[big][None, None, :]) & (owners[big] >= 0)[None, None, :]
            touch = touch[same.any(axis=(1, 2))]
        pairs.append(np.stack([np.full(len(touch), big), touch], axis=1))
    return pairs


def grid_pairs(tri: np.ndarray, group: np.ndarray | None = None, owners: np.ndarray | None = None) -> np.ndarray:
    """(p, 2) pairs i < j of triangles (t, 3, 3) whose bounding boxes overlap, found through a
    uniform grid of cells of the median triangle's size (for meshes of very different triangle
    sizes, where a radius search around the largest finds far too many): each triangle is listed
    in the cells its box covers, those covering more than 4096 cells are tested against all.
    group: (t,) pairs within one group are left out (triangles known not to cross each other);
    owners: (t, k) the solids each triangle bounds (-1: none), only pairs of one solid are made."""
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    extent = np.max(hi - lo, axis=1)
    cell = max(float(np.median(extent)), 1e-300)
    c0 = np.floor((lo - lo.min(axis=0)) / cell).astype(np.int64)
    c1 = np.floor((hi - lo.min(axis=0)) / cell).astype(np.int64)
    span = c1 - c0 + 1
    covered = np.prod(span, axis=1)
    large = covered > 4096
    dims = c1.max(axis=0) + 1
    owners = np.zeros((len(tri), 1), np.int64) if owners is None else np.asarray(owners, np.int64).reshape(len(tri), -1)
    listed = np.flatnonzero((~large[:, None] & (owners >= 0)).reshape(-1))  # (triangle, owner) slots
    tri_of, owner_of = listed // owners.shape[1], owners.reshape(-1)[listed]
    entry = np.repeat(np.arange(len(tri_of)), covered[tri_of])
    step = np.arange(len(entry)) - np.repeat(offsets_of(covered[tri_of])[:-1], covered[tri_of])
    t_of = tri_of[entry]
    sx, sy = span[t_of, 0], span[t_of, 1]
    cx = c0[t_of, 0] + step % sx
    cy = c0[t_of, 1] + (step // sx) % sy
    cz = c0[t_of, 2] + step // (sx * sy)
    key = ((owner_of[entry] * dims[2] + cz) * dims[1] + cy) * dims[0] + cx  # (solid, cell)
    grp = np.zeros(len(tri), np.int64) if group is None else np.asarray(group, np.int64) - int(np.min(group))
    run = key * (int(grp.max()) + 1) + grp[t_of] if len(t_of) else key  # (solid, cell, group) runs
    order = np.lexsort((t_of, run))
    key, t_of, run = key[order], t_of[order], run[order]
    cell_end = np.searchsorted(key, key, side="right")
    # partners: the later triangles of the cell (of the other groups when groups are given)
    after = np.searchsorted(run, run, side="right") if group is not None else np.arange(len(key)) + 1
    partners = cell_end - after
    first = np.repeat(np.arange(len(key)), partners)
    second = np.repeat(after, partners) + (np.arange(int(partners.sum())) - np.repeat(offsets_of(partners)[:-1], partners))
    i, j = t_of[first], t_of[second]
    # a pair shares every cell its boxes' intersection covers: keep it in the lowest one only, and
    # under the lowest of the solids both bound
    corner = np.floor((np.maximum(lo[i], lo[j]) - lo.min(axis=0)) / cell).astype(np.int64)
    n_cells = dims[0] * dims[1] * dims[2]
    keep = key[first] % n_cells == (corner[:, 2] * dims[1] + corner[:, 1]) * dims[0] + corner[:, 0]
    solid = key[first] // n_cells
    shared = (owners[i][:, :, None] == owners[j][:, None, :]) & (owners[i] >= 0)[:, :, None]
    lowest_shared = np.where(shared.any(axis=2), owners[i], np.iinfo(np.int64).max).min(axis=1)
    keep &= solid == lowest_shared
    pairs = [np.column_stack([i[keep], j[keep]]), *_large_pairs(lo, hi, large, owners)]
    pairs = np.concatenate(pairs)
    keep = pairs[:, 0] != pairs[:, 1]
    if group is not None:
        keep &= group[pairs[:, 0]] != group[pairs[:, 1]]
    pairs = np.sort(pairs[keep], axis=1)
    a, b = pairs[:, 0], pairs[:, 1]
    overlap = np.all((lo[a] <= hi[b]) & (lo[b] <= hi[a]), axis=1)
    return pairs[overlap]


def crossing_triangles(vertices: np.ndarray, triangles: np.ndarray, tol: float, candidates=None) -> np.ndarray:
    """(p, 2) pairs of triangles (indices into ``triangles`` (t, 3)) that share no vertex and
    interpenetrate by more than ``tol`` along every separating axis. candidates: the function
    giving the pairs to test from the triangles' corners (t, 3, 3) (default a radius search)."""
    tri = np.asarray(vertices, dtype=np.float64)[triangles]
    pairs = (candidates or _candidate_pairs)(tri)
    if not len(pairs):
        return pairs
    shared = (triangles[pairs[:, 0]][:, :, None] == triangles[pairs[:, 1]][:, None, :]).any(axis=(1, 2))
    pairs = pairs[~shared]
    out = []
    for lo in range(0, len(pairs), 200_000):
        chunk = pairs[lo : lo + 200_000]
        a, b = tri[chunk[:, 0]], tri[chunk[:, 1]]
        ea, eb = a - np.roll(a, 1, axis=1), b - np.roll(b, 1, axis=1)
        axes = [cross(ea[:, 0], ea[:, 1]), cross(eb[:, 0], eb[:, 1])]
        axes += [cross(ea[:, i], eb[:, j]) for i in range(3) for j in range(3)]
        separated = np.zeros(len(chunk), bool)
        for axis in axes:
            length = np.linalg.norm(axis, axis=1)
            usable = length > 1e-12 * max(tol, 1e-300) ** 2
            n = axis / np.where(usable, length, 1.0)[:, None]
            pa = np.einsum("pki,pi->pk", a, n)
            pb = np.einsum("pki,pi->pk", b, n)
            gap = np.maximum(pb.min(1) - pa.max(1), pa.min(1) - pb.max(1))
            separated |= usable & (gap > -tol)
        out.append(chunk[~separated])
    return np.concatenate(out) if out else np.zeros((0, 2), np.int64)


def nesting_errors(vertices: np.ndarray, triangles: np.ndarray, scale: float) -> list:
    """[(component, winding just inside, winding just outside)] of the bodies (connected components
    of the surface) that are not inside exactly once: a mesh whose surfaces do not cross."""
    from .polygons import connected_labels

    tri = np.asarray(vertices, dtype=np.float64)[triangles]
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    count, label = connected_labels(len(vertices), edges)
    face_label = label[triangles[:, 0]]
    normal = cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(normal, axis=1)
    errors = []
    for c in np.unique(face_label):
        faces = np.flatnonzero(face_label == c)
        f = faces[np.argmax(area[faces])]  # its largest face: probe just either side of its centroid
        n = normal[f] / area[f]
        centre = tri[f].mean(axis=0)
        step = 1e-6 * max(scale, 1e-300)
        inside, outside = ray_winding(np.stack([centre - step * n, centre + step * n]), vertices, triangles)
        if (inside, outside) != (1, 0):
            errors.append((int(c), int(inside), int(outside)))
    return errors


def solidity_report(vertices: np.ndarray, triangles: np.ndarray, scale: float) -> str:
    """"" for a closed, oriented mesh that encloses every point at most once, else what is wrong and
    where (one line)."""
    crossing = crossing_triangles(vertices, triangles, 1e-9 * scale)
    if len(crossing):
        body = _bodies(triangles)
        apart = body[crossing[:, 0]] != body[crossing[:, 1]]
        first = crossing[np.argmax(apart)] if apart.any() else crossing[0]
        where = np.asarray(vertices)[triangles[first[0]]].mean(axis=0).round(6).tolist()
        if apart.all():
            return (f"bodies of the mesh cross each other ({len(crossing)} pairs of triangles intersect, first near "
                    f"{where}): overlapping bodies enclose some space twice")
        return (f"the surface crosses itself ({len(crossing)} pairs of triangles intersect, "
                f"{int((~apart).sum())} within one body, first near {where}): that space is enclosed twice")
    nested = nesting_errors(vertices, triangles, scale)
    if nested:
        return (f"{len(nested)} bod{'y is' if len(nested) == 1 else 'ies are'} inside another of the same "
                f"orientation (winding number {nested[0][1]} inside): that space is enclosed twice")
    return ""


def _bodies(triangles: np.ndarray) -> np.ndarray:
    """(t,) the body of each triangle: triangles joined through shared edges (bodies that touch at a
    vertex only are two, as ``trimesh.Trimesh.split`` has them, which ``--repair`` unites)."""
    from .polygons import connected_labels

    t = len(triangles)
    edges = np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(t), 3)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    e, o = edges[order], owner[order]
    same = np.all(e[1:] == e[:-1], axis=1)
    return connected_labels(t, np.stack([o[:-1][same], o[1:][same]], axis=1))[1]
