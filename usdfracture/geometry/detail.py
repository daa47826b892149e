"""Cut-face detail: rough fracture surfaces that stay crack-free (``build --noise``).

Each planar cut face (a *region*: the faces between two shards in one plane) is triangulated
finely -- a fan from the centroid of each of its polygons, every fan triangle cut into m x m -- and
its inner vertices are moved along the face's normal by a fractal gradient noise field seeded by
the build's seed, tapered to zero at the face's boundary. Every vertex is stored once, in the
fracture's shared array, and both shards of a face use the same triangles (wound each way), so a
moved vertex moves for both: the crack width stays 0 and the volumes still sum to the source's.
The polygons' edges -- where three cells meet, where a cut meets the source's surface -- do not
move: the outside of the asset is unchanged. Each displaced face is a height field over its
plane, so it cannot fold. On convex cells each point moves at most 90 % of the way to where
another face of the cell it enters is nearer (``_zone_limited``): faces cannot cross, with no test.
The pieces of cells a mesh source leaves get the same bound among their cut faces, and a face that
would cross the source's surface (an exact triangle-triangle test) gets its amplitude halved until
nothing crosses; merged shards (unions of cells) get that test against every face.

The physics of a detailed asset stays the planar fracture's (``DetailedFracture.planar``): its
cells tile exactly and start touching, so they are the colliders; mass properties come from the
detailed shards.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import InputError
from .polygons import next_in_polygon, offsets_of, polygon_of_slot, unit_normals
from .clip import ClippedFracture
from .tjunctions import split_t_junctions
from .shards import ConvexFracture, Fracture, ShardFaces

MAX_SEGMENTS = 16  #: most pieces a fan triangle's edge is cut into (m); m^2 triangles each
CLAMP_ROUNDS = 6  #: halvings of a crossing face's amplitude before it is left flat
TAPER = 0.3  #: the displacement ramps up over this fraction of the shard size from a face's edge


@dataclass(frozen=True)
class Noise:
    """Cut-face detail, lengths as fractions of the typical shard size s = (volume / n)^(1/3).

    amplitude: largest displacement (fraction of s); frequency: bumps per s of the first octave;
    octaves: noise layers, each at twice the frequency; roughness: amplitude gain per octave;
    resolution: target edge length of the refined faces (fraction of s)."""

    amplitude: float
    frequency: float = 1.5
    octaves: int = 3
    roughness: float = 0.5
    resolution: float = 0.15

    def check(self) -> "Noise":
        for name, value, low, high in (("--noise", self.amplitude, 0.0, 1.0), ("--noise-frequency", self.frequency, 1e-3, 100.0),
                                       ("--noise-octaves", self.octaves, 1, 8), ("--noise-roughness", self.roughness, 0.0, 1.0),
                                       ("--noise-resolution", self.resolution, 1e-3, 1.0)):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) or not np.isfinite(value) \
                    or not low <= value <= high:
                raise InputError(f"{name} must be a number from {low:g} to {high:g}, got {value!r}")
        if not float(self.octaves).is_integer():
            raise InputError(f"--noise-octaves must be an integer, got {self.octaves!r}")
        return self


def gradient_noise(points: np.ndarray, seed: int) -> np.ndarray:
    """(k,) Perlin-style gradient noise in about [-1, 1] at ``points`` (k, 3) (one feature per unit
    length), deterministic for ``seed``: lattice gradients from an integer hash, quintic fade."""
    from .dedup import row_hash

    cell = np.floor(points)
    frac = points - cell
    cell = cell.astype(np.int64)
    fade = frac * frac * frac * (frac * (frac * 6.0 - 15.0) + 10.0)
    edges = np.array([[1, 1, 0], [-1, 1, 0], [1, -1, 0], [-1, -1, 0], [1, 0, 1], [-1, 0, 1], [1, 0, -1], [-1, 0, -1],
                      [0, 1, 1], [0, -1, 1], [0, 1, -1], [0, -1, -1]], np.float64)
    owner = np.full(len(points), int(seed), np.int64)
    total = np.zeros(len(points))
    for corner in np.ndindex(2, 2, 2):
        d = np.array(corner)
        key = row_hash((cell + d).astype(np.uint64), owner)
        gradient = edges[(key % np.uint64(12)).astype(np.int64)]
        weight = np.prod(np.where(d == 1, fade, 1.0 - fade), axis=1)
        total += weight * np.einsum("ij,ij->i", gradient, frac - d)
    return total


def fractal_noise(points: np.ndarray, noise: Noise, size: float, seed: int) -> np.ndarray:
    """(k,) octaves of ``gradient_noise`` at ``points`` (k, 3) (stage units), in about [-1, 1]."""
    total, norm = np.zeros(len(points)), 0.0
    for octave in range(int(noise.octaves)):
        gain = noise.roughness ** octave
        total += gain * gradient_noise(points * (noise.frequency * 2.0**octave / size), seed * 16 + octave)
        norm += gain
    return total / max(norm, 1e-300)


class DetailedFracture(Fracture):
    """A ``Fracture`` whose cut faces are refined and displaced (see the module docstring); the
    shards, sites and surface are ``planar``'s. ``faces.region`` names each cut triangle's planar
    face; ``clamped``: how many of the ``regions`` faces had their amplitude lowered."""

    def __init__(self, planar: Fracture, vertices: np.ndarray, faces: ShardFaces, region_normals: np.ndarray,
                 clamped: int, noise: Noise) -> None:
        self.planar = planar
        self._sites_of(planar)
        self.site_of_shard = planar.site_of_shard
        self.vertices = vertices
        self.faces = faces
        self.region_normals = region_normals
        self.regions = len(region_normals)
        self.clamped = clamped
        self.noise = noise

    @property
    def collider(self) -> Fracture:
        return self.planar

    @property
    def convex(self) -> np.ndarray:
        return np.zeros(len(self), dtype=bool)

    def collision_hulls(self, i: int) -> list:
        return self.planar.collision_hulls(i)

    @cached_property
    def triangle_count(self) -> int:
        return int((self.faces.sizes - 2).sum())


def typical_size(fr: Fracture) -> float:
    """(volume / n)^(1/3): the length the noise options are fractions of."""
    return float((fr.volume / len(fr)) ** (1.0 / 3.0))


def roughen(fr: Fracture, noise: Noise, seed: int = 0) -> DetailedFracture:
    """The fracture with its cut faces refined and displaced by ``noise`` (seeded by ``seed``).

    Each cut polygon is refined on its own (m from its size and the target edge length), its
    edges left as they are: every edge of the planar fracture stays where it was, shared by the
    same faces, so nothing else needs to know. Polygons smaller than the target stay flat."""
    noise.check()
    faces, v = fr.faces, fr.vertices
    size = typical_size(fr)
    h = noise.resolution * size
    side_a = np.flatnonzero(faces.is_cut & (faces.neighbor > faces.shard))
    normals = unit_normals(v, faces.offsets, faces.vertex_ids)[side_a]
    region, region_normal, region_pair = _regions(faces.shard[side_a], faces.neighbor[side_a], normals)
    corners = _polygon_corners(faces, side_a, v)
    reach = np.zeros(len(side_a))  # largest distance of a corner from its polygon's centroid
    np.maximum.at(reach, corners.poly, np.linalg.norm(v[corners.ids] - corners.centroid[corners.poly], axis=1))
    segments = np.clip(np.ceil(reach / h), 1, MAX_SEGMENTS).astype(np.int64)
    refined = reach >= h
    grid = _refine(corners, np.flatnonzero(refined), segments, v)
    moving = np.arange(len(v), len(grid.points))  # every new point lies inside its polygon
    moving_poly = grid.point_poly
    base = grid.points
    bump = fractal_noise(base[moving], noise, size, seed) * noise.amplitude * size
    bump *= _taper(base[moving], moving_poly, corners, v, TAPER * size)
    moving_region = region[moving_poly]
    sub_region = region[grid.triangle_poly]
    flat = np.r_[np.flatnonzero(~faces.is_cut), side_a[~refined]]  # polygons kept: the surface, small cuts
    flat_region = np.r_[np.full(int((~faces.is_cut).sum()), -1), region[~refined]]
    # convex cells: a bound that needs no test; pieces of convex cells (a mesh source): the same bound
    # keeps their cut faces apart, and only the source's surface is left to test against
    cells = isinstance(fr, ConvexFracture)
    pieces = isinstance(fr, ClippedFracture)
    if cells or pieces:
        height = _zone_limited(bump, base[moving], moving_region, region_pair, region_normal, faces, v,
                               planes=np.ones(len(faces), bool) if cells else faces.is_cut)
        clamped = np.unique(moving_region[np.abs(height) < np.abs(bump)])
    else:
        height, clamped = bump, np.zeros(0, np.int64)
    if not cells:
        def crossing(height):  # the regions of triangles that cross another of one of their shards
            vertices = base.copy()
            vertices[moving] += height[:, None] * region_normal[moving_region]
            return _crossing_regions(vertices, base, grid.triangles, sub_region, region_pair, region_normal, faces,
                                     flat, size, cut_against_cut=not pieces)

        height, lowered = _halved_until_clear(height, moving_region, len(region_normal), crossing)
        clamped = np.union1d(clamped, lowered)
    vertices = base.copy()
    vertices[moving] += height[:, None] * region_normal[moving_region]
    out = _assemble(faces, flat, flat_region, grid.triangles, sub_region, region_pair, len(fr))
    out = split_t_junctions(out, vertices, 1e-9 * fr.solid.scale)  # a surface vertex on a cut face's edge
    return DetailedFracture(fr, vertices, out, region_normal, len(clamped), noise)


def _halved_until_clear(bump: np.ndarray, point_region: np.ndarray, n_regions: int, crossing):
    """(heights (k,), the regions lowered): ``bump`` with the regions ``crossing(heights)`` names
    halved, ``CLAMP_ROUNDS`` times at most, then left flat (a flat face is the planar fracture's)."""
    scale = np.ones(n_regions)
    lowered = np.zeros(n_regions, bool)
    for round_ in range(CLAMP_ROUNDS + 1):
        height = bump * scale[point_region]
        hit = crossing(height)
        if not len(hit):
            break
        lowered[hit] = True
        scale[hit] = 0.0 if round_ == CLAMP_ROUNDS - 1 else scale[hit] * 0.5
    return height, np.flatnonzero(lowered)


ZONE_MARGIN = 0.9  #: a point moves at most this fraction of the way to where another face is nearer


def _zone_limited(bump: np.ndarray, points: np.ndarray, point_region: np.ndarray, region_pair: np.ndarray,
                  region_normal: np.ndarray, faces: ShardFaces, v: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """(k,) the displacements ``bump`` (along each region's normal, + into the higher shard) of
    ``points`` (k, 3) on convex cells, limited so each point stays nearer its own face than any
    other face of the cell it moves into.

    In a convex cell the points nearer face F than any other face form a zone over F; a point
    x of F pushed in by s stays in it while s <= reach(x) = min over the other faces G of
    dist_G(x) / (1 - n_G . n_F). reach is concave in x, so the zone is convex and a triangle
    whose corners stay in it does too; zones of different faces do not overlap, so displaced
    faces cannot cross each other. Faces on the solid's surface do not move at all. planes: (f,)
    bool, the incidences whose planes bound the cells (all of a convex cell's; the cut faces of a
    piece of one, which bound a convex region holding it: its other faces are the source's)."""
    normals = unit_normals(v, faces.offsets, faces.vertex_ids)  # (f, 3) outward per incidence
    offsets = np.einsum("ij,ij->i", normals, v[faces.vertex_ids[faces.offsets[:-1]]])
    into = np.where(bump > 0, region_pair[point_region, 1], region_pair[point_region, 0])  # the cell it enters
    n_face = region_normal[point_region] * np.where(bump > 0, -1.0, 1.0)[:, None]  # F's outward normal there
    reach = np.full(len(points), np.inf)
    count = np.diff(faces.shard_start)[into]
    chunk = 2_000_000
    start = 0
    while start < len(points):  # in chunks of at most ``chunk`` (point, face) pairs
        stop = start + max(1, int(np.searchsorted(np.cumsum(count[start:]), chunk)))
        rows = np.arange(start, min(stop, len(points)))
        k = count[rows]
        point = np.repeat(rows, k)
        face = np.repeat(faces.shard_start[into[rows]], k) + (np.arange(int(k.sum())) - np.repeat(offsets_of(k)[:-1], k))
        cos = np.einsum("ij,ij->i", normals[face], n_face[point])
        other = (cos < 1.0 - 1e-9) & planes[face]  # not F itself
        gap = np.maximum(offsets[face] - np.einsum("ij,ij->i", normals[face], points[point]), 0.0)
        ratio = np.where(other, gap / np.maximum(1.0 - cos, 1e-300), np.inf)
        np.minimum.at(reach, point, ratio)
        start = rows[-1] + 1
    return np.sign(bump) * np.minimum(np.abs(bump), ZONE_MARGIN * reach)


def _regions(shard, neighbor, normals):
    """(region of each side-A cut incidence, unit normal (r, 3) outward for the lower shard,
    (r, 2) the shard pair): faces between one pair of shards in one plane are one region."""
    q = np.round(normals * 1e6).astype(np.int64)
    key = np.column_stack([shard, neighbor, q])
    _, first, region = np.unique(key, axis=0, return_index=True, return_inverse=True)
    region = region.reshape(-1)
    return region, normals[first], np.column_stack([shard[first], neighbor[first]])


@dataclass(frozen=True)
class _Corners:
    """The corners of the side-A cut polygons: ids (k,) with nxt (k,) the next corner, poly (k,)
    the polygon (index into side A) of each, centroid (p, 3)."""

    ids: np.ndarray
    nxt: np.ndarray
    poly: np.ndarray
    centroid: np.ndarray


def _polygon_corners(faces: ShardFaces, incidences: np.ndarray, v: np.ndarray) -> _Corners:
    offsets, ids = faces.polygons(incidences)
    sizes = np.diff(offsets)
    poly = polygon_of_slot(offsets)
    centroid = np.zeros((len(incidences), 3))
    np.add.at(centroid, poly, v[ids])
    centroid /= np.maximum(sizes, 1)[:, None]
    return _Corners(ids, ids[next_in_polygon(offsets)], poly, centroid)


@dataclass(frozen=True)
class _Grid:
    """The refined polygons: points (nv + new, 3) (the shared vertices, then the new points, each
    inside one polygon: ``point_poly`` (new,)); triangles (t, 3) with ``triangle_poly`` (t,)."""

    points: np.ndarray
    point_poly: np.ndarray
    triangles: np.ndarray
    triangle_poly: np.ndarray


def _template(m: int):
    """A fan triangle (a = the centroid, b, c = two corners) cut into m rows parallel to bc, its
    outer edge bc left whole: (nodes (k, 2) as (i, j) steps of 1/m along ab and ac, with b = (m, 0)
    and c = (0, m) last, triangles (t, 3) into the nodes, wound as abc)."""
    nodes = [(i, j) for j in range(m) for i in range(m - j)] + [(m, 0), (0, m)]
    index = {n: k for k, n in enumerate(nodes)}
    tris = []
    for (i, j) in nodes[:-2]:
        if i + j + 1 <= m - 1:
            tris.append((index[(i, j)], index[(i + 1, j)], index[(i, j + 1)]))
        if i + j + 2 <= m - 1:
            tris.append((index[(i + 1, j)], index[(i + 1, j + 1)], index[(i, j + 1)]))
    row = [index[(m - 1 - t, t)] for t in range(m)]  # the last row, from the ab side to the ac side
    b, c, half = index[(m, 0)], index[(0, m)], (m - 1) // 2
    tris += [(row[t], b, row[t + 1]) for t in range(half)]
    tris.append((row[half], b, c))
    tris += [(row[t], c, row[t + 1]) for t in range(half, m - 1)]
    return np.array(nodes), np.array(tris, np.int64)


def _refine(corners: _Corners, refined: np.ndarray, segments: np.ndarray, v: np.ndarray) -> _Grid:
    """Each refined polygon fanned from its centroid, each fan triangle cut by ``_template`` with
    its polygon's m: the spokes (centroid to corner) are split, shared by the two fan triangles
    beside them; the polygon's edges are not."""
    new_points, new_poly, tris, tri_poly = [], [], [], []
    next_id = len(v)
    for m in np.unique(segments[refined]).tolist():
        polys = refined[segments[refined] == m]
        rank = np.full(len(segments), -1)
        rank[polys] = np.arange(len(polys))
        use = np.flatnonzero(rank[corners.poly] >= 0)  # corners of these polygons, polygon by polygon
        k = len(use)
        poly = corners.poly[use]
        centroid_id = next_id + rank[poly]  # one centroid per polygon
        next_id += len(polys)
        spoke_base = next_id + np.arange(k) * (m - 1)  # m - 1 points on the spoke of each corner
        next_id += k * (m - 1)
        nodes, sub = _template(m)
        i, j = nodes[:, 0], nodes[:, 1]
        inner = (i > 0) & (j > 0)
        n_inner = int(inner.sum())
        inner_base = next_id + np.arange(k) * n_inner
        next_id += k * n_inner
        nxt_local = _next_corner_local(poly)  # the fan triangle's c: the next corner's spoke
        node_id = np.empty((k, len(nodes)), np.int64)
        for col, (ii, jj) in enumerate(nodes.tolist()):
            if (ii, jj) == (0, 0):
                node_id[:, col] = centroid_id
            elif (ii, jj) == (m, 0):
                node_id[:, col] = corners.ids[use]
            elif (ii, jj) == (0, m):
                node_id[:, col] = corners.nxt[use]
            elif jj == 0:
                node_id[:, col] = spoke_base + ii - 1
            elif ii == 0:
                node_id[:, col] = spoke_base[nxt_local] + jj - 1
        node_id[:, inner] = inner_base[:, None] + np.arange(n_inner)[None, :]
        a = corners.centroid[poly]
        b, c = v[corners.ids[use]], v[corners.nxt[use]]
        t = np.arange(1, m) / m
        spokes = a[:, None] + t[None, :, None] * (b - a)[:, None]  # (k, m - 1, 3)
        w_b, w_c = i[inner] / m, j[inner] / m
        inner_pts = a[:, None] + w_b[None, :, None] * (b - a)[:, None] + w_c[None, :, None] * (c - a)[:, None]
        new_points += [corners.centroid[polys], spokes.reshape(-1, 3), inner_pts.reshape(-1, 3)]
        new_poly += [polys, np.repeat(poly, m - 1), np.repeat(poly, n_inner)]
        tris.append(node_id[:, sub].reshape(-1, 3))
        tri_poly.append(np.repeat(poly, len(sub)))
    return _Grid(np.vstack([v, *new_points]), np.concatenate([np.zeros(0, np.int64), *new_poly]),
                 np.vstack([np.zeros((0, 3), np.int64), *tris]), np.concatenate([np.zeros(0, np.int64), *tri_poly]))


def _next_corner_local(poly: np.ndarray) -> np.ndarray:
    """(k,) for corners listed polygon by polygon (``poly`` (k,) non-decreasing), the position of
    the next corner of the same polygon (the first after the last)."""
    start = np.searchsorted(poly, poly, side="left")
    end = np.searchsorted(poly, poly, side="right")
    at = np.arange(len(poly)) + 1
    return np.where(at == end, start, at)


def _taper(points: np.ndarray, point_poly: np.ndarray, corners: _Corners, v: np.ndarray, width: float) -> np.ndarray:
    """(k,) smoothstep of each point's distance to its polygon's edges over ``width``."""
    n_polys = len(corners.centroid)
    order = np.argsort(point_poly, kind="stable")
    p_start = np.searchsorted(point_poly[order], np.arange(n_polys + 1))
    c_start = np.searchsorted(corners.poly, np.arange(n_polys + 1))
    p0, p1 = v[corners.ids], v[corners.nxt]
    distance = np.full(len(points), np.inf)
    for r in np.flatnonzero(np.diff(p_start)).tolist():
        rows = order[p_start[r] : p_start[r + 1]]
        s0, s1 = p0[c_start[r] : c_start[r + 1]], p1[c_start[r] : c_start[r + 1]]
        seg = s1 - s0
        rel = points[rows][:, None, :] - s0[None]
        t = np.clip(np.einsum("psd,sd->ps", rel, seg) / np.maximum(np.einsum("sd,sd->s", seg, seg), 1e-300), 0.0, 1.0)
        gap = rel - t[:, :, None] * seg[None]
        distance[rows] = np.sqrt(np.einsum("psd,psd->ps", gap, gap).min(axis=1))
    x = np.clip(distance / width, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _crossing_regions(vertices, base, sub_tris, sub_region, region_pair, region_normal, faces: ShardFaces,
                      flat: np.ndarray, size: float, cut_against_cut: bool = True) -> np.ndarray:
    """Regions with a triangle that crosses another triangle of the same shard: each cut triangle
    once, against each other (unless ``cut_against_cut`` is False: a bound already keeps them apart)
    and the fanned polygons kept flat (``flat`` incidences). A face pushed into another shard
    crosses that shard's boundary, a face of one of its own shards."""
    from .intersect import crossing_triangles, grid_pairs
    from .polygons import fan_triangles

    flat_tris, flat_poly = fan_triangles(*faces.polygons(flat))
    tris = np.vstack([sub_tris, flat_tris])
    tri_region = np.r_[sub_region, np.full(len(flat_tris), -1)]
    owners = np.vstack([region_pair[sub_region], np.column_stack([faces.shard[flat], faces.neighbor[flat]])[flat_poly]])
    # each triangle lies in a slab about its planar face's plane, as thick as its vertices moved
    normal = np.vstack([region_normal[sub_region], unit_normals(vertices, faces.offsets, faces.vertex_ids)[flat][flat_poly]])
    anchor = np.vstack([base[sub_tris[:, 0]], vertices[flat_tris[:, 0]]])
    moved = np.linalg.norm(vertices - base, axis=1)
    slab = np.r_[moved[sub_tris].max(axis=1), np.zeros(len(flat_tris))] + 1e-9 * size
    offset = np.einsum("ij,ij->i", normal, anchor)

    def candidates(corners):
        # a displaced region is a height field over its plane (its triangles cannot cross each
        # other) and the flat polygons are the planar fracture's: only pairs across groups can
        # cross; and only where each triangle reaches into the other's slab
        pairs = grid_pairs(corners, tri_region if cut_against_cut else np.minimum(tri_region, 0), owners)
        keep = np.ones(len(pairs), bool)
        for p, q in ((0, 1), (1, 0)):
            a, b = pairs[:, p], pairs[:, q]
            d = np.einsum("tkd,td->tk", corners[b], normal[a]) - offset[a][:, None]
            keep &= (d.min(axis=1) <= slab[a]) & (d.max(axis=1) >= -slab[a])
        return pairs[keep]

    pairs = crossing_triangles(vertices, tris, 1e-9 * size, candidates)
    hit = tri_region[pairs.reshape(-1)] if len(pairs) else np.zeros(0, np.int64)
    return np.unique(hit[hit >= 0])


def _assemble(faces: ShardFaces, flat: np.ndarray, flat_region: np.ndarray, sub_tris: np.ndarray,
              sub_region: np.ndarray, region_pair: np.ndarray, n: int) -> ShardFaces:
    """The detailed ``ShardFaces``, sorted by shard: the polygons kept (the surface once, the small
    cut ones for both shards) and the cut triangles, the lower shard of a pair wound as refined,
    the higher one reversed (the first corner kept)."""
    f_offsets, f_ids = faces.polygons(flat)
    f_sizes = np.diff(f_offsets)
    slot_poly = polygon_of_slot(f_offsets)
    local = np.arange(len(f_ids)) - f_offsets[slot_poly]
    reversed_ids = f_ids[f_offsets[slot_poly] + (f_sizes[slot_poly] - local) % f_sizes[slot_poly]]
    cut = flat_region >= 0
    c = np.flatnonzero(cut)
    t = len(sub_tris)
    a, b = region_pair[sub_region, 0], region_pair[sub_region, 1]
    shard = np.r_[faces.shard[flat], faces.neighbor[flat[c]], a, b]
    neighbor = np.r_[faces.neighbor[flat], faces.shard[flat[c]], b, a]
    surface_id = np.r_[faces.surface_id[flat], np.full(len(c) + 2 * t, -1)]
    region = np.r_[flat_region, flat_region[c], sub_region, sub_region]
    sizes = np.r_[f_sizes, f_sizes[c], np.full(2 * t, 3)]
    all_ids = np.concatenate([f_ids, reversed_ids[np.repeat(cut, f_sizes)], sub_tris.reshape(-1),
                              sub_tris[:, [0, 2, 1]].reshape(-1)])
    k = len(flat)
    key = np.r_[np.arange(k), c, k + np.arange(t), k + np.arange(t)]  # a deterministic order in each shard
    order = np.lexsort((key, shard))
    offsets = offsets_of(sizes)
    slots = np.repeat(offsets[order] - offsets_of(sizes[order])[:-1], sizes[order]) + np.arange(int(sizes.sum()))
    shard = shard[order]
    return ShardFaces(shard=shard, neighbor=neighbor[order], surface_id=surface_id[order],
                      offsets=offsets_of(sizes[order]), vertex_ids=all_ids[slots],
                      shard_start=np.searchsorted(shard, np.arange(n + 1)), region=region[order])
