"""Voronoi cells intersected with a closed mesh (manifold3d): any genus, several bodies.

The cells come from the exact convex path (``voronoi_cells`` in a box a little larger than the
mesh); each cell is intersected with the mesh by one manifold3d boolean, and a cell that cuts the
mesh into separate pieces gives one shard per piece. Every triangle keeps a face id through the
boolean: below the mesh's triangle count it is the source triangle it lies in, above it the cell
face (of the cell complex) it lies on, which names the neighbour across it. Vertices that
coincide to ``MERGE_TOL`` of the model size are then merged into one shared array, so neighbours
store the same numbers on their common cut faces.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np

from ..errors import FractureError, InputError
from .polygons import offsets_of
from .shards import SOURCE_SURFACE, ConvexFracture, Fracture, ShardFaces
from .solids import Box, MeshSolid, barycentric, to_manifold
from .voronoi import sites_moved, voronoi_cells_snapped

MERGE_TOL = 1e-12  #: vertices closer than this (relative to the model size) are one vertex
CONVEX_TOL = 1e-6  #: a shard is convex when no vertex lies this far (relative) above a face plane


class ClippedFracture(Fracture):
    """Shards of a closed mesh: the pieces of each Voronoi cell inside it.

    vertices: (nv, 3) float64 shared by all shards; site_of_shard: (n,) the site of each shard.
    Faces are convex polygons (the boolean's triangles joined where they tile one,
    ``merge_convex_polygons``); ``faces.surface_id`` is the source triangle of each surface face.
    """

    def __init__(self, solid: MeshSolid, sites: np.ndarray, vertices: np.ndarray, site_of_shard: np.ndarray,
                 faces: ShardFaces, *, density: float = 1.0, seed: int | None = None, method: str = "given",
                 boolean_seconds: float = 0.0) -> None:
        self.solid = solid
        self.sites = sites
        self.vertices = vertices
        self.site_of_shard = site_of_shard
        self.faces = faces
        self.density = float(density)
        self.seed = seed
        self.method = method
        self.boolean_seconds = boolean_seconds
        self._hulls: dict = {}

    @cached_property
    def convex(self) -> np.ndarray:
        """(n,) bool: no shard vertex lies more than ``CONVEX_TOL`` of the model size above any
        of the shard's face planes, tested on the points as stored (rounded to float32): a thin
        triangle's plane tilts with that rounding, and a reader sees only the stored points."""
        tol = CONVEX_TOL * self.solid.scale
        stored = self.vertices.astype(np.float32).astype(np.float64)
        return np.array([shard_is_convex(stored[s.global_vertex_ids], s.face_counts, s.face_indices, tol)
                         for s in self.shards],
                        dtype=bool)

    def collision_hulls(self, i: int) -> list:
        """Convex pieces of shard ``i`` (each (k, 3) hull points); see ``collision.convex_pieces``."""
        if self.convex[i]:
            return [self.shards[i].points]
        if i not in self._hulls:
            from .collision import convex_pieces

            s = self.shards[i]
            self._hulls[i] = convex_pieces(s.points, _triangles(s))
        return self._hulls[i]


def _triangles(shard) -> np.ndarray:
    """(t, 3) fan triangles of a shard's (convex) faces, into its own points."""
    from .polygons import fan_triangles_of_counts

    return fan_triangles_of_counts(shard.face_counts, shard.face_indices)[0]


def shard_is_convex(points: np.ndarray, counts, indices, tol: float) -> bool:
    """Whether the closed polygon mesh (points (k, 3), face counts, face indices) is convex: every
    point lies at most ``tol`` above the plane of every face (its whole-polygon normal through its
    centroid, so a thin face's rounding does not tilt it)."""
    from .polygons import offsets_of, polygon_of_slot, vector_areas

    offsets = offsets_of(np.asarray(counts, dtype=np.int64))
    indices = np.asarray(indices, dtype=np.int64)
    area = vector_areas(points, offsets, indices)
    length = np.linalg.norm(area, axis=1)
    keep = length > 0
    n = area[keep] / length[keep, None]
    centre = np.stack([np.bincount(polygon_of_slot(offsets), points[indices][:, k], minlength=len(area))
                       for k in range(3)], axis=1) / np.diff(offsets)[:, None]
    height = points @ n.T - np.einsum("ij,ij->i", n, centre[keep])
    return bool(height.max(initial=-np.inf) <= tol)


def check_sites_inside(solid: MeshSolid, sites: np.ndarray) -> None:
    """Raise ``InputError`` if any site is outside the mesh."""
    outside = np.flatnonzero(~solid.contains(sites))
    if len(outside):
        raise InputError(f"{len(outside)} of {len(sites)} sites lie outside the mesh (first: site {outside[0]} at "
                         f"{np.round(sites[outside[0]], 6).tolist()}); every site must be inside the solid")


def clip_fracture(solid: MeshSolid, sites: np.ndarray, *, density: float = 1.0, seed=None,
                  method: str = "given", engine: str = "auto") -> ClippedFracture:
    """Voronoi shards of ``sites`` (n, 3), all inside the closed mesh ``solid`` (checked for given
    sites; generated ones are drawn inside); engine: the Delaunay engine (``delaunay.resolve_engine``)."""
    import time

    if method == "given":
        check_sites_inside(solid, sites)
    lo, hi = solid.bounds
    pad = 1e-3 * solid.scale
    box = Box(hi - lo + 2 * pad, (hi + lo) / 2)
    given = sites
    complex_, sites, engine = voronoi_cells_snapped(sites, box, engine)
    cells = ConvexFracture(box, sites, complex_)
    t0 = time.perf_counter()
    pieces = _cut_cells(solid, cells)
    boolean_seconds = time.perf_counter() - t0
    if not pieces:
        raise FractureError("no piece of any cell lies inside the mesh")
    vertices, site_of_shard, faces = _assemble(solid, cells, pieces)
    fr = ClippedFracture(solid, sites, vertices, site_of_shard, faces, density=density, seed=seed,
                         method=method, boolean_seconds=boolean_seconds)
    fr.sites_moved = sites_moved(given, sites)
    fr.delaunay = engine
    return fr


def _cut_cells(solid: MeshSolid, cells: ConvexFracture) -> list:
    """[(cell, points (k, 3), triangles (t, 3), face_id (t,))] for every piece of every cell inside
    the mesh, cells in order, the pieces of a cell by decreasing volume."""
    n_src = len(solid.triangles)
    mesh = solid.manifold
    source_normals = triangle_normals(solid.vertices, solid.triangles)
    tris, tri_inc = cells.faces.triangles()
    tri_cell = cells.faces.shard[tri_inc]
    tri_face = cells.faces.complex_face[tri_inc]
    tri_start = np.searchsorted(tri_cell, np.arange(len(cells) + 1))
    pieces = []
    for i in range(len(cells)):
        t = tris[tri_start[i] : tri_start[i + 1]]
        used, local = np.unique(t, return_inverse=True)
        cell_face_id = n_src + tri_face[tri_start[i] : tri_start[i + 1]]
        cell = to_manifold(cells.vertices[used], local.reshape(-1, 3), cell_face_id)
        inside = mesh ^ cell
        if inside.is_empty():
            continue
        parts = sorted(inside.decompose(), key=lambda m: -m.volume())
        known_ids = np.r_[np.arange(n_src), cell_face_id]
        known_normals = np.r_[source_normals, triangle_normals(cells.vertices, t)]
        for part in parts:
            out = part.to_mesh64()
            piece = (i, np.asarray(out.vert_properties, dtype=np.float64)[:, :3],
                     np.asarray(out.tri_verts, dtype=np.int64), np.asarray(out.face_id, dtype=np.int64))
            check_face_ids(*piece[1:], known_ids, known_normals)
            pieces.append(piece)
    return pieces


#: twice a triangle's area against its longest edge squared below which its normal is not compared
SLIVER = 1e-9


def triangle_normals(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(t, 3) unit normals of ``triangles`` (t, 3) into ``points`` (m, 3) (zero for a degenerate one)."""
    p = points[triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def check_face_ids(points, triangles, face_id, known_ids, known_normals):
    """Raise ``FractureError`` unless every triangle the boolean returned (``points`` (p, 3),
    ``triangles`` (t, 3), their ``face_id`` (t,)) carries the id of a face it lies on (``known_ids``
    (k,) with their unit ``known_normals`` (k, 3)): the bonds and the
    interior/surface split are read from those ids, and a manifold3d that loses them (3.0.x)
    would give an asset without bonds or materials and no error."""
    import manifold3d

    normals = triangle_normals(points, triangles)
    # a sliver's normal is rounding (a boolean can leave one: twice its area 1.8e-11 of its longest
    # edge squared, its normal reversed, on a 50 m torus): only triangles with a normal are compared
    p = points[triangles]
    twice_area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    longest = np.max(np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2), axis=1)
    solid = twice_area > SLIVER * longest**2
    order = np.argsort(known_ids, kind="stable")
    at = np.clip(np.searchsorted(known_ids[order], face_id), 0, len(order) - 1)
    known = known_ids[order][at] == face_id
    agree = np.einsum("ij,ij->i", normals, known_normals[order][at]) > 0.99
    if not np.all(known & (agree | ~solid)):
        version = getattr(manifold3d, "__version__", "this version")
        raise FractureError(f"manifold3d {version} did not keep the face ids through the boolean "
                            f"({np.count_nonzero(~known | (solid & ~agree))} of {len(face_id)} triangles wrong): "
                            "install manifold3d 3.1 or newer (pip install -U manifold3d)")


def _assemble(solid: MeshSolid, cells: ConvexFracture, pieces: list):
    """(shared vertices, the site of each shard, the ``ShardFaces`` of the pieces)."""
    n_src = len(solid.triangles)
    site_of_shard = np.array([p[0] for p in pieces], dtype=np.int64)
    counts = np.array([len(p[1]) for p in pieces])
    base = np.r_[0, np.cumsum(counts)]
    points = np.vstack([p[1] for p in pieces])
    tris = np.vstack([p[2] + base[k] for k, p in enumerate(pieces)])
    face_id = np.concatenate([p[3] for p in pieces])
    tri_shard = np.repeat(np.arange(len(pieces)), [len(p[2]) for p in pieces])
    # one vertex for points that coincide to MERGE_TOL (the two sides of a cut face)
    key = np.round(points / (MERGE_TOL * solid.scale)).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    vertices = points[first]
    tris = inverse.reshape(-1)[tris]
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    tris, face_id, tri_shard = tris[ok], face_id[ok], tri_shard[ok]
    neighbor = _neighbors(cells, site_of_shard, vertices, tris, face_id - n_src, tri_shard)
    neighbor[face_id < n_src] = SOURCE_SURFACE
    offsets, vertex_ids, first = merge_convex_polygons(vertices, tris, np.stack([tri_shard, face_id, neighbor], 1))
    shard = tri_shard[first]
    return vertices, site_of_shard, ShardFaces(
        shard=shard, neighbor=neighbor[first], surface_id=np.where(face_id[first] < n_src, face_id[first], -1),
        offsets=offsets, vertex_ids=vertex_ids, shard_start=np.searchsorted(shard, np.arange(len(pieces) + 1)),
    )


def merge_convex_polygons(vertices: np.ndarray, tris: np.ndarray, key: np.ndarray):
    """Triangles (t, 3) that share a ``key`` (t, k) (shard, what they lie on, the neighbour across)
    joined into one polygon where they make a convex one without inner vertices (a cut face, or a
    source triangle the cell clipped): (offsets, vertex ids, first triangle of each polygon), the
    polygons in the order of their first triangles. The boolean's sliver triangles go (after
    float32 rounding a sliver's plane tilts: a convex shard looks concave), and a polygon's normal
    is that of its whole area. Fan triangles of the polygons cover the same area: mass integrals
    are unchanged."""

    order = np.lexsort(key.T[::-1])
    sorted_key = key[order]
    start = np.flatnonzero(np.r_[True, np.any(sorted_key[1:] != sorted_key[:-1], axis=1)])
    sizes = np.diff(np.r_[start, len(order)])
    polys, firsts = [], []
    for s0, size in zip(start.tolist(), sizes.tolist()):
        group = order[s0 : s0 + size]
        loop = _convex_loop(vertices, tris[group]) if size > 1 else None
        if loop is None:
            polys += [t for t in tris[group]]
            firsts += group.tolist()
        else:
            polys.append(loop)
            firsts.append(int(group.min()))
    rank = np.argsort(np.array(firsts), kind="stable")
    polys = [polys[k] for k in rank]
    return (offsets_of([len(p) for p in polys]), np.concatenate(polys).astype(np.int64),
            np.array(firsts, dtype=np.int64)[rank])


def _convex_loop(vertices: np.ndarray, tris: np.ndarray):
    """The boundary of consistently wound triangles (k, 3) as one vertex loop, when they tile a
    convex polygon with every vertex on its boundary; else None."""
    a = tris.reshape(-1)
    b = tris[:, [1, 2, 0]].reshape(-1)
    edges = set(zip(a.tolist(), b.tolist()))
    boundary = {u: v for u, v in edges if (v, u) not in edges}
    if len(boundary) != len(tris) + 2 or len(set(boundary.values())) != len(boundary):
        return None  # inner vertices, a hole, or a vertex the boundary passes twice
    loop = [min(boundary)]
    while len(loop) <= len(boundary):
        nxt = boundary[loop[-1]]
        if nxt == loop[0]:
            break
        loop.append(nxt)
    if len(loop) != len(boundary):
        return None  # several loops
    p = vertices[loop]
    area = np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
    turn = np.cross(p - np.roll(p, 1, axis=0), np.roll(p, -1, axis=0) - p) @ area
    if np.any(turn < -1e-12 * (area @ area)):
        return None  # a reflex corner: kept as triangles (renderers fan polygons)
    return np.array(loop)


def _neighbors(cells: ConvexFracture, site_of_shard, vertices, tris, cell_face, tri_shard) -> np.ndarray:
    """(t,) the shard across each cut triangle (``cell_face`` >= 0: its face in the cell complex).

    The cell across is known from the complex; when that cell left several pieces, the piece
    whose triangles on the same face contain this triangle's centroid is the neighbour."""
    neighbor = np.full(len(tris), SOURCE_SURFACE, dtype=np.int64)
    cut = np.flatnonzero(cell_face >= 0)
    fc = cells.complex.face_cells[cell_face[cut]]
    own = site_of_shard[tri_shard[cut]]
    other = np.where(fc[:, 0] == own, fc[:, 1], fc[:, 0])
    pieces_of = np.searchsorted(site_of_shard, np.arange(len(cells) + 1))  # shards are sorted by site
    n_pieces = np.diff(pieces_of)[other]
    single = n_pieces == 1
    neighbor[cut[single]] = pieces_of[other[single]]
    if np.any(n_pieces == 0):
        raise FractureError("internal error: a cut face borders a cell with no piece inside the mesh")
    centroid = vertices[tris].mean(axis=1)
    for k in np.flatnonzero(~single):
        t = cut[k]
        lo, hi = pieces_of[other[k]], pieces_of[other[k] + 1]
        cand = np.flatnonzero((cell_face == cell_face[t]) & (tri_shard >= lo) & (tri_shard < hi))
        corners = vertices[tris[cand]]
        score = barycentric(centroid[t], corners[:, 0], corners[:, 1], corners[:, 2]).min(axis=1)
        neighbor[t] = tri_shard[cand[np.argmax(score)]]
    return neighbor
