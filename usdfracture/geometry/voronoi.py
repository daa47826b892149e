"""Voronoi cells of sites inside a convex solid, built as one shared polyhedral complex.

Method: the Delaunay triangulation (``delaunay``: Qhull, or TetGen when installed) of the sites
plus eight far "sentinel" points gives the Voronoi diagram as its dual: a Voronoi vertex per
tetrahedron (its circumcentre) and a Voronoi face per Delaunay edge (the ring of tetrahedra around
it). The sentinels are so far away that they change no cell inside the solid, but close every cell.
The cells that leave the solid are then clipped by its planes in vectorised passes, each pass
cutting every cell by at most one plane (see ``plane_passes``).

Every vertex is stored once and referenced by index from every face that uses it, and every face
is stored once for the two cells it separates, so neighbouring cells share bit-identical vertex
coordinates: the crack width is exactly zero by construction.

Degenerate input (co-spherical sites such as a regular grid, sites on the solid's faces) is handled
by taking the circumcentre of flat tetrahedra from Qhull's merged facet hyperplane, merging
circumcentres of adjacent tetrahedra that coincide within tolerance, dropping faces of zero area
and splitting the edges of their neighbours where such a face leaves a T-junction.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .delaunay import Tetrahedra, qhull, resolve_engine, triangulate
from ..errors import FractureError, InputError
from .polygons import (connected_labels, cross, group_starts, next_in_polygon, offsets_of, perimeters,
                       polygon_of_slot, rows, sort_with_index, vector_areas)
from .solids import ConvexSolid
from .threads import join_csr, map_ranges, ranges

#: relative tolerances, scaled by the solid's size (bounding-box diagonal)
MERGE_TOL = 1e-10  # circumcentres closer than this are one Voronoi vertex
SNAP_TOL = 1e-12  # vertices closer than this to a clipping plane lie on it
FLAT_TET = 1e-8  # tetrahedra with |det| below this times (edge length)^3 are flat
MIN_SITE_SEPARATION = 1e-9  # sites closer than this are rejected as duplicates
#: sites whose cells come out too degenerate to cut (a hair off co-spherical: a lattice jittered by
#: ~1e-12 to 1e-6) are tried again snapped to a grid of this step times the solid's size (rounded down
#: to a power of two), which moves a site by at most half a step. A finer grid (2^-20) splits some
#: lattice planes by steps that float32 cannot store the cells of
SNAP_GRID = 2.0**-16

# the six edges of a tetrahedron as local vertex indices (i, j) and the opposite edge (k, l)
_EDGE_I = np.array([0, 0, 0, 1, 1, 2])
_EDGE_J = np.array([1, 2, 3, 2, 3, 3])
_EDGE_K = np.array([2, 1, 1, 0, 0, 0])
_EDGE_L = np.array([3, 3, 2, 3, 2, 1])
#: the sign of each permutation (i, j, k, l): (p_i, p_j, p_k, p_l) has the tetrahedron's orientation times it
_EDGE_PARITY = np.array([1, -1, 1, 1, -1, 1])


@dataclass
class CellComplex:
    """Convex cells that share vertices and faces.

    vertices: (nv, 3) float64 coordinates.
    face_offsets: (nf + 1,) int64, face ``f`` uses ``face_vertices[face_offsets[f]:face_offsets[f+1]]``.
    face_vertices: (m,) int64 vertex indices; each face is a convex polygon.
    face_cells: (nf, 2) int64, the cell the face bounds and the cell across it. The polygon winds
        counter-clockwise seen from outside the first cell (its normal points into the second).
        A negative second cell ``-1 - k`` means the face lies on plane ``k`` of the solid.
    """

    vertices: np.ndarray
    face_offsets: np.ndarray
    face_vertices: np.ndarray
    face_cells: np.ndarray

    @property
    def n_faces(self) -> int:
        return len(self.face_cells)

    def face_sizes(self) -> np.ndarray:
        return np.diff(self.face_offsets)


def check_sites(sites: np.ndarray, solid: ConvexSolid) -> np.ndarray:
    """Validate sites (n, 3): finite, inside or on the solid (duplicates are caught on the triangulation)."""
    sites = np.ascontiguousarray(sites, dtype=np.float64)
    if sites.ndim != 2 or sites.shape[1] != 3:
        raise InputError(f"sites must be an (n, 3) array, got shape {sites.shape}")
    if len(sites) < 1:
        raise InputError("at least one site is needed (n >= 1)")
    if not np.all(np.isfinite(sites)):
        raise InputError("sites contain NaN or infinite coordinates")
    scale = solid.scale
    outside = np.flatnonzero(solid.signed_distance_bound(sites) > SNAP_TOL * scale)
    if len(outside):
        i = int(outside[0])
        raise InputError(
            f"{len(outside)} site(s) lie outside the solid (first: site {i} at {sites[i].tolist()}); "
            "give sites inside the solid or on its surface"
        )
    return sites


def voronoi_cells_snapped(sites: np.ndarray, solid: ConvexSolid,
                          engine: str = "auto") -> tuple[CellComplex, np.ndarray, str]:
    """(the Voronoi cells of ``sites`` (n, 3) clipped to ``solid``, (n, 3) the sites they are the
    cells of, the Delaunay engine they came from): the sites themselves, or, where their cells are
    too degenerate to cut, the sites snapped to a grid of ``SNAP_GRID`` (``snap_to_grid``). Raises
    the first error where snapping does not help. engine: as ``delaunay.resolve_engine`` takes."""
    sites = np.asarray(sites, dtype=np.float64)
    engine = resolve_engine(engine)
    try:
        cells, used = voronoi_cells(sites, solid, engine)
        return cells, sites, used
    except FractureError as error:  # the sites passed check_sites: only their cells failed
        first = error
    snapped = snap_to_grid(sites, solid)
    try:
        cells, used = voronoi_cells(snapped, solid, engine)
        return cells, snapped, used
    except (FractureError, InputError):  # still degenerate, or snapping made duplicates
        raise first from None


def snap_to_grid(sites: np.ndarray, solid) -> np.ndarray:
    """(n, 3) the sites rounded to a grid of ``SNAP_GRID`` times the solid's size (a power of two,
    from its bounds' low corner); a site that snapping would take out of the solid stays put."""
    sites = np.asarray(sites, dtype=np.float64)
    lo = solid.bounds[0]
    step = 2.0 ** np.floor(np.log2(SNAP_GRID * solid.scale))
    snapped = lo + np.round((sites - lo) / step) * step
    if isinstance(solid, ConvexSolid):
        outside = solid.signed_distance_bound(snapped) > SNAP_TOL * solid.scale
    else:
        outside = ~solid.contains(snapped)
    snapped[outside] = sites[outside]
    return snapped


def sites_moved(given: np.ndarray, cut: np.ndarray) -> float:
    """How far (solid units) the farthest of the sites ``cut`` (n, 3) is from its ``given`` (n, 3)."""
    return float(np.linalg.norm(np.asarray(cut, float) - np.asarray(given, float), axis=1).max()) if len(given) else 0.0


def voronoi_cells(sites: np.ndarray, solid: ConvexSolid, engine: str = "auto") -> tuple[CellComplex, str]:
    """(the Voronoi cells of ``sites`` (n, 3) clipped to ``solid``, cell ``i`` the one of site ``i``;
    the Delaunay engine they came from: ``engine`` (as ``delaunay.resolve_engine`` takes), or
    ``qhull`` where TetGen's tetrahedra could not stand in for Qhull's)."""
    sites = check_sites(sites, solid)
    engine = resolve_engine(engine)
    scale = solid.scale
    # work in a space-filling-curve order: Qhull and every gather after it get cache-friendly
    order = spatial_order(sites)
    cx, engine = _delaunay_dual(sites[order], solid, order, engine)
    inner, boundary = _split_at_boundary(cx, solid, SNAP_TOL * scale)
    normals, offsets = solid.normals, solid.offsets
    stages = [np.arange(len(normals))]
    if len(normals) > 32:
        # A vertex far outside a finely tessellated solid lies outside every plane facing it, so
        # the hull cells would meet hundreds of planes each. Cut them first by coarser polytopes a
        # little larger than the solid (support planes in 26, then 200 directions): each finer
        # stage then only meets the cells near it, and a pass takes many planes at once.
        for k in (26, 200) if len(normals) > 400 else (26,):
            extra_n = fibonacci_directions(k)
            extra_d = (solid.vertices @ extra_n.T).max(axis=0) + 1e-3 * scale
            stages.insert(-1, np.arange(len(normals), len(normals) + k))
            normals, offsets = np.vstack([normals, extra_n]), np.concatenate([offsets, extra_d])
    for candidates in stages:
        for plane_of_cell in plane_passes(boundary, normals, offsets, SNAP_TOL * scale, len(sites), candidates):
            boundary = clip_by_planes(boundary, plane_of_cell, normals, offsets, SNAP_TOL * scale, len(sites))
    cx = _compact(_concat(inner, boundary))
    if np.any(cx.face_cells[:, 1] >= len(sites)) or np.any(cx.face_cells[:, 1] < -len(solid.normals)):
        raise FractureError("internal error: a sentinel cell or a support polytope face reaches into the solid")
    cells = cx.face_cells
    cx.face_cells = np.where(cells >= 0, order[np.maximum(cells, 0)], cells)
    return cx, engine


# --------------------------------------------------------------------------- Delaunay dual


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """Interleave two zero bits after each of the low 21 bits of v (uint64)."""
    v = v & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def spatial_order(points: np.ndarray) -> np.ndarray:
    """(n,) permutation sorting points (n, 3) along a Morton (Z-order) curve; stable for ties."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    q = ((points - lo) / span * (2**21 - 1)).astype(np.uint64)
    code = _spread_bits(q[:, 0]) | (_spread_bits(q[:, 1]) << np.uint64(1)) | (_spread_bits(q[:, 2]) << np.uint64(2))
    return np.argsort(code, kind="stable")


def sentinels(solid: ConvexSolid) -> np.ndarray:
    """(8, 3) points farther from the solid than its diameter, enclosing it (slightly irregular)."""
    lo, hi = solid.bounds
    centre = (lo + hi) / 2.0
    reach = 4.0 * max(solid.scale, np.finfo(float).tiny)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    jitter = 1.0 + 0.01 * np.array([0.13, 0.37, 0.71, 0.29, 0.53, 0.97, 0.11, 0.83])
    return centre + reach * signs * jitter[:, None] * np.array([1.0, 1.031, 0.977])


def _circumcentres(points: np.ndarray, tri: Tetrahedra) -> tuple[np.ndarray, np.ndarray] | None:
    """((t, 3) circumcentres, (t,) int8 orientation: the sign of each tetrahedron's volume with its
    points in stored order, 0 where it is flat). Flat tetrahedra take their circumcentre from
    Qhull's (merged) facet hyperplane; None where there is a flat one and the triangulation has no
    hyperplanes. In cache-sized pieces (``threads``)."""
    parts = map_ranges(lambda t0, t1: _raw_circumcentres(points, tri.simplices[t0:t1]),
                       ranges(len(tri.simplices), 16_384))
    centres = np.concatenate([c for c, _ in parts])
    orient = np.concatenate([o for _, o in parts])
    flat = orient == 0
    if flat.any():
        if tri.equations is None:
            return None
        eq = tri.equations[flat]
        centres[flat] = -eq[:, :3] / (2.0 * eq[:, 3:4] * tri.paraboloid_scale)
    return centres, orient


def _raw_circumcentres(points: np.ndarray, simplices: np.ndarray):
    """((t, 3) circumcentres by the formula, (t,) int8 sign of the volume, 0 where the tetrahedron
    is flat and the formula is not to be trusted)."""
    a = rows(points, simplices[:, 0])
    b = rows(points, simplices[:, 1]) - a
    c = rows(points, simplices[:, 2]) - a
    d = rows(points, simplices[:, 3]) - a
    cd, db, bc = cross(c, d), cross(d, b), cross(b, c)
    det = np.einsum("ij,ij->i", b, cd)
    num = (
        np.einsum("ij,ij->i", b, b)[:, None] * cd
        + np.einsum("ij,ij->i", c, c)[:, None] * db
        + np.einsum("ij,ij->i", d, d)[:, None] * bc
    )
    edge = np.sqrt(np.maximum(np.maximum((b * b).sum(1), (c * c).sum(1)), (d * d).sum(1)))
    orient = np.sign(det).astype(np.int8)
    orient[np.abs(det) <= FLAT_TET * edge**3] = 0
    with np.errstate(divide="ignore", invalid="ignore"):
        return a + num / (2.0 * det)[:, None], orient


def _merge_labels(centres: np.ndarray, neighbors: np.ndarray, tol: float):
    """(t,) label of each tetrahedron's Voronoi vertex: adjacent coincident circumcentres share one.

    Returns None when no two circumcentres coincide (the usual case for random sites).
    """
    def close_pairs(t0: int, t1: int) -> np.ndarray:
        t = np.repeat(np.arange(t0, t1), 4)
        nb = neighbors[t0:t1].reshape(-1)
        once = nb > t  # each adjacent pair once (the hull's -1 never)
        t, nb = t[once], nb[once]
        diff = rows(centres, t) - rows(centres, nb)
        close = np.einsum("ij,ij->i", diff, diff) <= tol * tol
        return np.stack([t[close], nb[close]], axis=1)

    pairs = np.concatenate(map_ranges(close_pairs, ranges(len(centres), 16_384)))
    if not len(pairs):
        return None
    _, labels = connected_labels(len(centres), pairs)
    return labels


def _delaunay_dual(sites: np.ndarray, solid: ConvexSolid, site_ids: np.ndarray,
                   engine: str) -> tuple[CellComplex, str]:
    """(the unclipped Voronoi complex of the sites (cells of sentinels appear only as neighbours),
    the engine whose tetrahedra it is the dual of: ``engine``, or ``qhull`` where TetGen's failed).

    site_ids: (n,) the caller's index of each site, for error messages.
    """
    n = len(sites)
    points = np.vstack([sites, sentinels(solid)])
    tri = triangulate(points, engine)
    found = None if tri is None else _circumcentres(points, tri)
    if found is None:  # TetGen merged duplicates or made a flat tetrahedron: Qhull says which, or merges facets
        tri = qhull(points)
        found = _circumcentres(points, tri)
    centres, orient = found
    if len(tri.coplanar):
        i, j = sorted(int(site_ids[k]) for k in tri.coplanar[0, [0, 2]])
        raise InputError(
            f"{len(tri.coplanar)} site(s) coincide with others (first: site {i} with site {j}); "
            "remove duplicate sites"
        )
    simplices = tri.simplices
    labels = _merge_labels(centres, tri.neighbors, MERGE_TOL * solid.scale)
    merged = labels is not None
    if merged:
        counts = np.bincount(labels)
        vertices = np.stack([np.bincount(labels, centres[:, k]) for k in range(3)], axis=1) / counts[:, None]
    else:
        vertices = centres

    (offsets, fverts), cells, ccw = _edge_rings(simplices, tri.neighbors, orient, n, len(points))
    _reject_close_sites(points, cells, n, MIN_SITE_SEPARATION * solid.scale, site_ids)
    if merged:
        fverts = labels[fverts]
    cx = _orient_faces(CellComplex(vertices, offsets, fverts, cells), points, ccw)
    if merged:
        offsets, fverts = _drop_repeats(cx.face_offsets[:-1], cx.face_vertices)
        cx = CellComplex(vertices, offsets, fverts, cells)
    if merged:
        cx = _select_faces(cx, np.diff(offsets) >= 3)
        cx = _remove_flat_faces(cx, MERGE_TOL * solid.scale, n)
    return cx, tri.engine


def _edge_rings(simplices, neighbors, orient, n_sites, n_pts):
    """The ring of tetrahedra around every Delaunay edge that touches a site.

    orient: (t,) int8 sign of each tetrahedron's volume (0: flat). Returns ((offsets (nf + 1,),
    tetrahedra (m,)), cells (nf, 2), ccw (nf,)): face ``f`` is the cycle of tetrahedra around edge
    ``cells[f] = (lo, hi)`` in walking order; ``ccw`` is +1 where that order is counter-clockwise
    about the axis lo -> hi, 0 where it is undecided (the start tetrahedron is flat).
    The walk steps from a tetrahedron to the neighbour across the face that contains the edge and
    the link vertex it did not enter by, so it needs no geometry and is exact for flat tetrahedra.
    It starts counter-clockwise: leaving the start through its face with link point l after
    entering by k is counter-clockwise when (lo, hi, k, l) is positively oriented, which is the
    start's orientation times the sign of that permutation of its points (``_EDGE_PARITY``).
    """
    s32 = simplices.astype(np.int32)
    va = np.take(s32, _EDGE_I, axis=1).reshape(-1)
    vb = np.take(s32, _EDGE_J, axis=1).reshape(-1)
    lo, hi = np.minimum(va, vb), np.maximum(va, vb)
    site_edge = np.flatnonzero(lo < n_sites)  # edges between sentinels bound no site's cell
    key = np.take(lo, site_edge).astype(np.int64) * n_pts + np.take(hi, site_edge)
    key, inc = sort_with_index(key, site_edge)
    first = group_starts(key)
    inc = inc[first]
    start_tet = inc // 6
    e = inc % 6
    lo, hi = key[first] // n_pts, key[first] % n_pts
    vk, vl = simplices[start_tet, _EDGE_K[e]], simplices[start_tet, _EDGE_L[e]]
    # the orientation of (lo, hi, k, l); local (i, j) is (hi, lo) where the start lists hi first
    sign = orient[start_tet] * _EDGE_PARITY[e] * np.where(va[inc] > vb[inc], -1, 1)
    v_in = np.where(sign < 0, vl, vk)
    ccw = (sign != 0).astype(np.int64)

    ring = _walk_rings(simplices, neighbors, start_tet, lo + hi, v_in)
    offsets, ring = ring
    return (offsets, ring), np.stack([lo, hi], axis=1), ccw


def _walk_rings(simplices, neighbors, start_tet, edge_sum, v_in):
    """Walk every ring: (offsets (nf + 1,), tetrahedra (m,)) in walking order, in pieces (``threads``).

    start_tet: (nf,) a tetrahedron of each ring; edge_sum: (nf,) lo + hi of its edge; v_in: (nf,)
    the link vertex the walk pretends to have entered by.
    """
    s32 = simplices.astype(np.int32)
    nbr = neighbors.astype(np.int64).reshape(-1)
    return join_csr(map_ranges(lambda f0, f1: _walk(s32, nbr, start_tet[f0:f1], edge_sum[f0:f1], v_in[f0:f1]),
                               ranges(len(start_tet), 65_536)))


def _walk(s32, nbr, start_tet, edge_sum, v_in):
    """``_walk_rings`` of some rings, all at once: s32 (t, 4) int32 tetrahedra, nbr (4 t,) their
    neighbours. Every ring has at least 3 tetrahedra, so the first two steps never close a ring
    and skip the bookkeeping."""
    n_faces = len(start_tet)
    g = np.arange(n_faces)
    cur, t0, base, v_in = start_tet.astype(np.int64), start_tet.astype(np.int64), edge_sum, v_in.astype(np.int64)
    steps = [(g, cur)]
    step = 0
    while len(g):
        step += 1
        tet_v = rows(s32, cur)
        slot = np.argmax(tet_v == v_in[:, None].astype(np.int32), axis=1)
        v_out = tet_v.sum(axis=1, dtype=np.int64) - base - v_in
        cur = nbr[cur * 4 + slot]
        if step >= 3:
            going = cur != t0
            if not going.all():
                g, cur, v_out, base, t0 = g[going], cur[going], v_out[going], base[going], t0[going]
        v_in = v_out
        steps.append((g, cur))
        if step > 10_000 or (len(cur) and cur.min() < 0):
            raise FractureError("internal error: a ring of tetrahedra around a site's edge does not close")
    sizes = np.zeros(n_faces, np.int64)
    for k, (gk, _) in enumerate(steps):
        sizes[gk] = k + 1
    offsets = offsets_of(sizes)
    ring = np.empty(int(offsets[-1]), np.int64)
    for k, (gk, ck) in enumerate(steps):
        ring[offsets[gk] + k] = ck
    return offsets, ring


def _reject_close_sites(points, cells, n_sites, tol, site_ids):
    """Raise if two sites are closer than ``tol``; the closest pair of sites is always a Delaunay edge."""
    both = cells[:, 1] < n_sites
    lo, hi = cells[both, 0], cells[both, 1]
    gap = rows(points, hi) - rows(points, lo)
    d2 = np.einsum("ij,ij->i", gap, gap)
    close = np.flatnonzero(d2 <= tol * tol)
    if len(close):
        i, j = sorted((int(site_ids[lo[close[0]]]), int(site_ids[hi[close[0]]])))
        raise InputError(
            f"sites {i} and {j} are {np.sqrt(d2[close[0]]):.3g} apart, closer than {tol:.3g} ({MIN_SITE_SEPARATION:g} "
            f"of the solid's size, where they cannot be cut apart): remove duplicate sites or move them apart "
            f"({len(close)} such pair(s))"
        )


def _orient_faces(cx: CellComplex, points: np.ndarray, ccw: np.ndarray) -> CellComplex:
    """Wind every face so its normal points from its first cell's site to the second's.

    ccw: (nf,) +1 where the ring was walked counter-clockwise (see ``_edge_rings``), 0 where that
    is undecided and the polygon's vector area tells.
    """
    flip = ccw < 0
    undecided = np.flatnonzero(ccw == 0)
    if len(undecided):
        sub = _select_faces(cx, ccw == 0)
        area = vector_areas(sub.vertices, sub.face_offsets, sub.face_vertices)
        c0, c1 = sub.face_cells[:, 0], sub.face_cells[:, 1]
        flip[undecided] = np.einsum("ij,ij->i", area, points[c1] - points[c0]) < 0
    if not flip.any():
        return cx
    sizes = cx.face_sizes()
    face = polygon_of_slot(cx.face_offsets)
    local = np.arange(len(cx.face_vertices)) - cx.face_offsets[face]
    src = np.where(flip[face], cx.face_offsets[face] + sizes[face] - 1 - local, np.arange(len(face)))
    return CellComplex(cx.vertices, cx.face_offsets, cx.face_vertices[src], cx.face_cells)


def _drop_repeats(start: np.ndarray, vid: np.ndarray):
    """Polygons given as groups of ``vid`` starting at ``start``, with cyclic repeats removed.

    Returns (offsets (nf + 1,), vertices (m,)).
    """
    m = len(vid)
    end = np.append(start[1:], m)
    group = np.repeat(np.arange(len(start)), end - start)
    prev = np.arange(m) - 1
    prev[start] = end - 1
    keep = vid != vid[prev]
    counts = np.bincount(group[keep], minlength=len(start))
    offsets = offsets_of(counts)
    return offsets, vid[keep].astype(np.int64)


def _select_faces(cx: CellComplex, mask: np.ndarray) -> CellComplex:
    """A complex with only the faces where ``mask`` (nf,) is true."""
    sizes = cx.face_sizes()
    slot_mask = np.repeat(mask, sizes)
    offsets = offsets_of(sizes[mask])
    return CellComplex(cx.vertices, offsets, cx.face_vertices[slot_mask], cx.face_cells[mask])


def cell_volumes(cx: CellComplex, sites: np.ndarray) -> np.ndarray:
    """(n,) cell volumes: each face's vector area (fanned from its first vertex v0) contributes
    ``(v0 - site) . area / 3`` to the cell it bounds and minus that to the cell across it.

    This equals the sum over the fan's tetrahedra from each site, so it is exact for the stored
    (possibly not exactly planar) polygons and the cells tile to rounding."""
    area = vector_areas(cx.vertices, cx.face_offsets, cx.face_vertices)
    v0 = rows(cx.vertices, cx.face_vertices[cx.face_offsets[:-1]])
    c0, c1 = cx.face_cells[:, 0], cx.face_cells[:, 1]
    inner = c1 >= 0
    vol = np.bincount(c0, np.einsum("ij,ij->i", v0 - rows(sites, c0), area), minlength=len(sites))
    vol -= np.bincount(c1[inner], np.einsum("ij,ij->i", v0[inner] - rows(sites, c1[inner]), area[inner]),
                       minlength=len(sites))
    return vol / 3.0


def _remove_flat_faces(cx: CellComplex, tol: float, n_sites: int) -> CellComplex:
    """Drop faces of zero area (degenerate input) and split neighbouring edges they leave T-junctions on."""
    area = np.linalg.norm(vector_areas(cx.vertices, cx.face_offsets, cx.face_vertices), axis=1)
    flat = area <= tol * perimeters(cx.vertices, cx.face_offsets, cx.face_vertices)
    if not flat.any():
        return cx
    sizes = cx.face_sizes()
    flat_slots = np.repeat(flat, sizes)
    loose = np.unique(cx.face_vertices[flat_slots])
    touched = np.unique(cx.face_cells[flat].reshape(-1))
    cx = _select_faces(cx, ~flat)
    cx = _split_edges_at(cx, loose, tol)
    _check_closed_cells(cx, touched[(touched >= 0) & (touched < n_sites)])
    return cx


def _split_edges_at(cx: CellComplex, candidates: np.ndarray, tol: float) -> CellComplex:
    """Insert candidate vertices into every face edge they lie on (within ``tol``), in order."""
    cand_pts = cx.vertices[candidates]
    is_cand = np.zeros(len(cx.vertices), bool)
    is_cand[candidates] = True
    sizes = cx.face_sizes()
    touched = np.flatnonzero(np.add.reduceat(is_cand[cx.face_vertices].astype(np.int64), cx.face_offsets[:-1]) > 0)
    new_faces: dict[int, np.ndarray] = {}
    for f in touched:
        poly = cx.face_vertices[cx.face_offsets[f] : cx.face_offsets[f + 1]]
        out: list[int] = []
        changed = False
        for i in range(len(poly)):
            a, b = int(poly[i]), int(poly[(i + 1) % len(poly)])
            out.append(a)
            pa, pb = cx.vertices[a], cx.vertices[b]
            seg = pb - pa
            length2 = float(seg @ seg)
            if length2 == 0.0:
                continue
            t = (cand_pts - pa) @ seg / length2
            off = np.linalg.norm(cand_pts - (pa + t[:, None] * seg), axis=1)
            hit = (t > 0) & (t < 1) & (off <= tol) & (candidates != a) & (candidates != b)
            if hit.any():
                changed = True
                out.extend(int(v) for v in candidates[hit][np.argsort(t[hit], kind="stable")])
        if changed:
            new_faces[int(f)] = np.array(out, dtype=np.int64)
    if not new_faces:
        return cx
    polys = [
        new_faces.get(f, cx.face_vertices[cx.face_offsets[f] : cx.face_offsets[f + 1]]) for f in range(len(sizes))
    ]
    offsets = offsets_of([len(p) for p in polys])
    return CellComplex(cx.vertices, offsets, np.concatenate(polys), cx.face_cells)


# --------------------------------------------------------------------------- clipping


def fibonacci_directions(k: int) -> np.ndarray:
    """(k, 3) unit vectors spread evenly over the sphere (a Fibonacci lattice)."""
    i = np.arange(k) + 0.5
    z = 1.0 - 2.0 * i / k
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def plane_distances(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(k, n) signed distances ``normals . x - offsets`` of points (n, 3) to k planes, one row per
    plane: computed plane by plane on contiguous coordinate rows, several times faster than the
    (n, 3) @ (3, k) product for a few planes (docs/benchmarks.md)."""
    if len(normals) > 16:
        return normals @ points.T - offsets[:, None]
    x, y, z = np.ascontiguousarray(points.T)
    out = np.empty((len(normals), len(points)))
    for k, (n, d) in enumerate(zip(normals.tolist(), offsets.tolist())):
        np.multiply(x, n[0], out=out[k])
        out[k] += y * n[1]
        out[k] += z * n[2]
        out[k] -= d
    return out


def _split_at_boundary(cx: CellComplex, solid: ConvexSolid, tol: float):
    """(inner, boundary): faces with no vertex outside the solid, and the rest (which get clipped)."""
    s_max = np.full(len(cx.vertices), -np.inf)
    for lo in range(0, len(solid.normals), 64):
        s_max = np.maximum(s_max, plane_distances(cx.vertices, solid.normals[lo : lo + 64],
                                                  solid.offsets[lo : lo + 64]).max(0))
    out = np.maximum.reduceat(s_max[cx.face_vertices], cx.face_offsets[:-1]) > tol
    return _select_faces(cx, ~out), _select_faces(cx, out)


def _concat(a: CellComplex, b: CellComplex) -> CellComplex:
    """Faces of ``a`` then ``b``; ``b.vertices`` must extend ``a.vertices``."""
    return CellComplex(
        b.vertices,
        np.concatenate([a.face_offsets, a.face_offsets[-1] + b.face_offsets[1:]]),
        np.concatenate([a.face_vertices, b.face_vertices]),
        np.vstack([a.face_cells, b.face_cells]),
    )


def plane_passes(cx: CellComplex, normals: np.ndarray, offsets: np.ndarray, tol: float, n_cells: int,
                 candidates: np.ndarray):
    """Yield ``plane_of_cell`` (n_cells,) arrays: each pass clips every cell by at most one plane.

    A cell is listed under every plane that one of its vertices lies outside of (cuts only shrink
    cells, so no pair appears later). A pass is a set of planes no two of which share a cell, so no
    two of them cut the same face or edge: built greedily in rounds, taking every plane that is the
    lowest-numbered undecided plane of all its cells, then ruling out the planes that share a cell
    with one taken. A box needs 3 passes (opposite faces together); a tessellated sphere about as
    many as the most planes one cell crosses, not one pass per plane.
    """
    n_planes = len(normals)
    cand_n, cand_d = normals[candidates], offsets[candidates]
    slot_cell0 = np.repeat(cx.face_cells[:, 0], cx.face_sizes())
    slot_cell1 = np.repeat(cx.face_cells[:, 1], cx.face_sizes())
    pairs = []
    step = max(1, 2_000_000 // max(1, len(candidates)))
    for lo in range(0, len(cx.face_vertices), step):
        v = cx.face_vertices[lo : lo + step]
        which, slot = np.nonzero(plane_distances(rows(cx.vertices, v), cand_n, cand_d) > tol)
        plane = candidates[which]
        for cells in (slot_cell0[lo : lo + step][slot], slot_cell1[lo : lo + step][slot]):
            ok = (cells >= 0) & (cells < n_cells)
            pairs.append(cells[ok] * n_planes + plane[ok])
    if not pairs:
        return
    key = np.unique(np.concatenate(pairs))
    cell, plane = key // n_planes, key % n_planes  # sorted by cell, then plane
    while len(cell):
        undecided = np.zeros(n_planes, bool)
        undecided[plane] = True
        chosen = np.zeros(n_planes, bool)
        while undecided.any():
            live = undecided[plane]
            lc, lp = cell[live], plane[live]
            first = group_starts(lc)
            lowest = np.full(n_cells, -1, np.int64)
            lowest[lc[first]] = lp[first]
            blocked = np.zeros(n_planes, bool)
            blocked[lp[lowest[lc] != lp]] = True
            take = undecided & ~blocked
            chosen |= take
            taken_cell = np.zeros(n_cells, bool)
            taken_cell[cell[chosen[plane]]] = True
            ruled_out = np.zeros(n_planes, bool)
            ruled_out[plane[taken_cell[cell] & ~chosen[plane]]] = True
            undecided &= ~take & ~ruled_out
        plane_of_cell = np.full(n_cells, -1, np.int64)
        sel = chosen[plane]
        plane_of_cell[cell[sel]] = plane[sel]
        yield plane_of_cell
        cell, plane = cell[~sel], plane[~sel]


def _slot_distances(cx: CellComplex, planes: np.ndarray, normals, offsets, tol) -> np.ndarray:
    """(m,) signed distance of each face slot's vertex to ``planes`` (m,) (-1: none, gives -1.0)."""
    has = planes >= 0
    s = np.full(len(planes), -1.0)
    if has.any():
        p = planes[has]
        s[has] = np.einsum("ij,ij->i", rows(cx.vertices, cx.face_vertices[has]), rows(normals, p)) - offsets[p]
    s[np.abs(s) <= tol] = 0.0
    return s


def clip_by_planes(cx: CellComplex, plane_of_cell: np.ndarray, normals: np.ndarray, offsets: np.ndarray,
                   tol: float, n_cells: int) -> CellComplex:
    """Keep the part of every cell ``c`` with ``normal . x <= offset`` of its plane ``plane_of_cell[c]``
    (-1: untouched); each cut cell gets a cap face on its plane.

    No two cells that share a vertex outside a plane may have different planes (``plane_passes``
    guarantees it), so every face and edge is cut by one plane. Vertices within ``tol`` of a plane
    count as on it. A new vertex is made once per cut edge, so all faces around the edge share it;
    for a plane normal to a coordinate axis it gets that coordinate exactly.
    """
    starts = cx.face_offsets[:-1]
    face_of_slot = polygon_of_slot(cx.face_offsets)
    c0, c1 = cx.face_cells[:, 0], cx.face_cells[:, 1]
    inner1 = (c1 >= 0) & (c1 < n_cells)
    p0 = plane_of_cell[c0]
    p1 = np.where(inner1, plane_of_cell[np.where(inner1, c1, 0)], -1)
    s0 = _slot_distances(cx, p0[face_of_slot], normals, offsets, tol)
    out0 = np.maximum.reduceat(s0, starts) > 0
    face_plane = np.where(out0, p0, -1)
    need1 = ~out0 & (p1 >= 0)
    if need1.any():
        s1 = _slot_distances(cx, np.where(need1, p1, -1)[face_of_slot], normals, offsets, tol)
        out1 = np.maximum.reduceat(s1, starts) > 0
        face_plane = np.where(out1 & need1, p1, face_plane)
        s = np.where((out1 & need1)[face_of_slot], s1, s0)
    else:
        s = s0
    any_out = face_plane >= 0
    if not any_out.any():
        return cx
    any_in = np.minimum.reduceat(np.where(any_out[face_of_slot], s, -1.0), starts) < 0
    clipped = any_out & any_in
    removed = any_out & ~any_in
    cut = np.zeros(n_cells, bool)
    cut[c0[any_out]] = True
    cut[c1[any_out & inner1]] = True

    vertices, clip_verts, clip_sizes = _clip_faces(cx, s, face_plane, clipped, face_of_slot, normals, offsets)
    kept = _assemble_faces(cx, vertices, clipped, removed, clip_verts, clip_sizes, face_of_slot)
    nv = len(cx.vertices)

    # on-plane vertices of faces that are dropped whole still bound the caps of their cells
    dropped_on = removed[face_of_slot] & (s == 0.0)
    dropped = (cx.face_cells[face_of_slot[dropped_on]], cx.face_vertices[dropped_on])
    caps = _caps(kept, nv, cut, plane_of_cell, normals, offsets, tol, dropped)
    return _append_faces(kept, *caps)


def _clip_faces(cx: CellComplex, s: np.ndarray, face_plane: np.ndarray, clipped: np.ndarray,
                face_of_slot: np.ndarray, normals: np.ndarray, offsets: np.ndarray):
    """The crossing faces clipped slot by slot: inside and on-plane vertices kept, one new vertex
    per crossing edge (shared by every face around it; on a plane normal to an axis it takes that
    coordinate exactly). s: (m,) signed distances of the slots to their face's plane (``face_plane``
    (f,)). Returns (vertices (v', 3) with the new ones after cx's, the clipped faces' vertices
    (c,), their sizes (f,) by face)."""
    slot_idx = np.flatnonzero(clipped[face_of_slot])
    nxt_local = next_in_polygon(cx.face_offsets)
    a = cx.face_vertices[slot_idx]
    b = cx.face_vertices[nxt_local[slot_idx]]
    sa, sb = s[slot_idx], s[nxt_local[slot_idx]]
    emit_a = sa <= 0
    crossing = ((sa < 0) & (sb > 0)) | ((sa > 0) & (sb < 0))
    swap = a > b
    lo, hi = np.where(swap, b, a)[crossing], np.where(swap, a, b)[crossing]
    s_lo, s_hi = np.where(swap, sb, sa)[crossing], np.where(swap, sa, sb)[crossing]
    nv = len(cx.vertices)
    ekey, first, inverse = np.unique(lo * nv + hi, return_index=True, return_inverse=True)
    elo, ehi = lo[first], hi[first]
    t = s_lo[first] / (s_lo[first] - s_hi[first])
    p_lo = rows(cx.vertices, elo)
    new_pts = p_lo + (rows(cx.vertices, ehi) - p_lo) * t[:, None]
    edge_plane = face_plane[face_of_slot[slot_idx[crossing]]][first]
    unit = np.abs(normals[edge_plane]) == 1.0
    snap = unit.sum(axis=1) == 1
    if snap.any():
        axis = np.argmax(unit[snap], axis=1)
        rows_snap = np.flatnonzero(snap)
        new_pts[rows_snap, axis] = offsets[edge_plane[snap]] * normals[edge_plane[snap], axis]
    new_ids = nv + np.arange(len(ekey))
    vertices = np.vstack([cx.vertices, new_pts])

    x_id = np.full(len(slot_idx), -1, dtype=np.int64)
    x_id[crossing] = new_ids[inverse]
    emit = emit_a.astype(np.int64) + crossing
    out_pos = np.cumsum(emit) - emit
    clip_verts = np.empty(int(emit.sum()), dtype=np.int64)
    clip_verts[out_pos[emit_a]] = a[emit_a]
    clip_verts[out_pos[crossing] + emit_a[crossing]] = x_id[crossing]
    clip_sizes = np.bincount(face_of_slot[slot_idx], weights=emit, minlength=len(cx.face_offsets) - 1).astype(np.int64)
    return vertices, clip_verts, clip_sizes


def _assemble_faces(cx: CellComplex, vertices: np.ndarray, clipped: np.ndarray, removed: np.ndarray,
                    clip_verts: np.ndarray, clip_sizes: np.ndarray, face_of_slot: np.ndarray) -> CellComplex:
    """The complex with untouched faces keeping their slots, ``clipped`` (f,) ones taking their new
    vertices (``_clip_faces``) and ``removed`` (f,) ones gone."""
    sizes = cx.face_sizes()
    starts = cx.face_offsets[:-1]
    keep_face = ~removed
    src_sizes = np.where(clipped, clip_sizes, sizes)
    total = offsets_of(src_sizes)
    fverts = np.empty(int(total[-1]), dtype=np.int64)
    untouched_slots = ~(clipped | removed)[face_of_slot]
    u_faces = face_of_slot[untouched_slots]
    fverts[total[u_faces] + (np.flatnonzero(untouched_slots) - starts[u_faces])] = cx.face_vertices[untouched_slots]
    c_first = offsets_of(clip_sizes[clipped])
    c_faces = np.repeat(np.flatnonzero(clipped), clip_sizes[clipped])
    fverts[total[c_faces] + (np.arange(len(clip_verts)) - np.repeat(c_first[:-1], clip_sizes[clipped]))] = clip_verts
    fverts = fverts[np.repeat(keep_face, src_sizes)]
    return CellComplex(vertices, offsets_of(src_sizes[keep_face]), fverts, cx.face_cells[keep_face])


def _caps(cx: CellComplex, n_old: int, cut: np.ndarray, plane_of_cell: np.ndarray, normals: np.ndarray,
          offsets: np.ndarray, tol: float, dropped):
    """Cap polygons for the cut cells, each on its cell's plane: (offsets, vertices, face_cells).

    n_old: vertices with an index from here on were made by the cut (on their plane by definition).
    dropped: ((k, 2) cells, (k,) vertices) on-plane vertices of faces removed whole by the cut.
    """
    n_cells = len(cut)
    slot_face = polygon_of_slot(cx.face_offsets)
    cells_of_slot, verts_of_slot = [], []
    drop_cells, drop_verts = dropped
    for side in (0, 1):
        cell = cx.face_cells[slot_face, side]
        sel = (cell >= 0) & (cell < n_cells)
        sel[sel] = cut[cell[sel]]
        idx = np.flatnonzero(sel)
        verts = cx.face_vertices[idx]
        planes = plane_of_cell[cell[idx]]
        d = np.einsum("ij,ij->i", rows(cx.vertices, verts), rows(normals, planes)) - offsets[planes]
        on = (np.abs(d) <= tol) | (verts >= n_old)
        cells_of_slot.append(cell[idx][on])
        verts_of_slot.append(verts[on])
        dc = drop_cells[:, side]
        ok = (dc >= 0) & (dc < n_cells)
        ok[ok] = cut[dc[ok]]
        cells_of_slot.append(dc[ok])
        verts_of_slot.append(drop_verts[ok])
    nv = len(cx.vertices)
    key = np.unique(np.concatenate(cells_of_slot) * nv + np.concatenate(verts_of_slot))
    cell, vert = key // nv, key % nv
    start = group_starts(cell)
    counts = np.diff(np.append(start, len(cell)))
    if np.any(counts < 3):
        bad = int(cell[start[np.argmax(counts < 3)]])
        raise FractureError(
            f"cell {bad} touches plane {int(plane_of_cell[bad])} of the solid in fewer than 3 points; "
            "the sites are too degenerate"
        )
    pts = rows(cx.vertices, vert)
    centre = np.add.reduceat(pts, start, axis=0) / counts[:, None]
    normal = rows(normals, plane_of_cell[cell[start]])
    helper = np.eye(3)[np.argmin(np.abs(normal), axis=1)]
    u = cross(normal, helper)
    u /= np.linalg.norm(u, axis=1)[:, None]
    w = cross(normal, u)
    r = pts - np.repeat(centre, counts, axis=0)
    angle = np.arctan2(np.einsum("ij,ij->i", r, np.repeat(w, counts, axis=0)),
                       np.einsum("ij,ij->i", r, np.repeat(u, counts, axis=0)))
    vert = vert[np.lexsort((angle, cell))]
    face_cells = np.stack([cell[start], -1 - plane_of_cell[cell[start]]], axis=1)
    return offsets_of(counts), vert, face_cells


def _append_faces(cx: CellComplex, offsets, fverts, face_cells) -> CellComplex:
    return _concat(cx, CellComplex(cx.vertices, offsets, fverts, face_cells))


def _compact(cx: CellComplex) -> CellComplex:
    """Drop unreferenced vertices, keeping the others in their order."""
    used = np.zeros(len(cx.vertices), bool)
    used[cx.face_vertices] = True
    remap = np.cumsum(used) - 1
    return CellComplex(cx.vertices[used], cx.face_offsets, remap[cx.face_vertices], cx.face_cells)


def cell_edges_closed(cx: CellComplex, cells: np.ndarray) -> np.ndarray:
    """(len(cells),) bool: each cell has faces, and every directed edge of its faces is matched by
    its reverse exactly once (a closed, consistently wound polyhedron)."""
    cells = np.asarray(cells, dtype=np.int64)
    face = polygon_of_slot(cx.face_offsets)
    a, b = cx.face_vertices, cx.face_vertices[next_in_polygon(cx.face_offsets)]
    c0, c1 = cx.face_cells[face, 0], cx.face_cells[face, 1]
    in0, in1 = np.isin(c0, cells), np.isin(c1, cells)
    # directed edges as each cell sees them (reversed for the second cell of a face)
    cell = np.concatenate([c0[in0], c1[in1]])
    u = np.concatenate([a[in0], b[in1]])
    v = np.concatenate([b[in0], a[in1]])
    nv = len(cx.vertices)
    fwd = np.sort((cell * nv + u) * nv + v)
    rev = (cell * nv + v) * nv + u
    pos = np.minimum(np.searchsorted(fwd, rev), max(len(fwd) - 1, 0))
    bad_cells = cell[fwd[pos] != rev] if len(fwd) else cell
    dup = fwd[1:] == fwd[:-1]
    bad = np.isin(cells, bad_cells) | np.isin(cells, (fwd[1:][dup] // nv) // nv) | ~np.isin(cells, cell)
    return ~bad


def _check_closed_cells(cx: CellComplex, cells: np.ndarray) -> None:
    """Raise if one of ``cells`` is not a closed, consistently wound polyhedron."""
    ok = cell_edges_closed(cx, cells)
    if not ok.all():
        raise FractureError(
            f"{int((~ok).sum())} cell(s) are not closed polyhedra after removing degenerate faces "
            f"(first: cell {int(cells[~ok][0])}); the sites are too degenerate for this solid: a hair off "
            "co-spherical (a lattice jittered by ~1e-12 to 1e-6 of the solid's size, which snapping to a grid "
            "did not mend); put them exactly on the lattice, or move them by more"
        )
