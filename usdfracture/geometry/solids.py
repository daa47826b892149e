"""Solids to fracture: convex polytopes (boxes, convex meshes, plane sets) and closed meshes.

A ``ConvexSolid`` is the domain the Voronoi cells are clipped to exactly. It is stored as outward
unit normals ``normals`` (k, 3) and offsets ``offsets`` (k,), the solid being
``normals @ x <= offsets``, together with its corner ``vertices`` (m, 3).
A ``MeshSolid`` is any closed, oriented triangle mesh (any genus, several bodies); its cells are
cut by a mesh boolean (see ``clip``). All lengths are in the solid's own units.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    import trimesh

from ..errors import InputError
from .intersect import ray_winding
from .polygons import connected_labels, cross


class _Bounded:
    """Bounds and size of a solid with corner or mesh ``vertices`` (m, 3)."""

    vertices: np.ndarray

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounds, min then max."""
        return np.array([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    @property
    def scale(self) -> float:
        """Length of the bounding-box diagonal: the model size every tolerance is scaled by."""
        lo, hi = self.bounds
        return float(np.linalg.norm(hi - lo))


@dataclass(frozen=True, eq=False)
class ConvexSolid(_Bounded):
    """A bounded convex polytope ``{x : normals @ x <= offsets}``.

    normals: (k, 3) float64 outward unit normals, one per distinct face plane.
    offsets: (k,) float64 plane offsets.
    vertices: (m, 3) float64 corners of the polytope.
    volume: exact volume (for boxes the product of the sides).
    """

    normals: np.ndarray
    offsets: np.ndarray
    vertices: np.ndarray
    volume: float
    name: str = "convex"

    def signed_distance_bound(self, points: np.ndarray) -> np.ndarray:
        """(n,) max over planes of ``n.x - d``: <= 0 inside, > 0 outside (exact distance off faces)."""
        points = np.asarray(points, dtype=np.float64)
        return (points @ self.normals.T - self.offsets).max(axis=1)

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """(n,) bool: points inside or within ``tol`` of the solid."""
        return self.signed_distance_bound(points) <= tol


def Box(size: ArrayLike = (1.0, 1.0, 1.0), center: ArrayLike = (0.0, 0.0, 0.0),
        rotation: ArrayLike | None = None) -> ConvexSolid:
    """A box of side lengths ``size`` centred at ``center``; ``rotation`` (3, 3) orients it.

    Without a rotation the box is axis-aligned, which lets cut vertices on its faces be snapped
    to the exact face coordinate.
    """
    size = np.asarray(size, dtype=np.float64).reshape(3)
    center = np.asarray(center, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(size)) or np.any(size <= 0):
        raise InputError(f"Box size must be three positive numbers, got {size.tolist()}")
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64).reshape(3, 3)
    if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
        raise InputError("Box rotation must be a proper rotation matrix (orthonormal, det +1)")
    half = size / 2.0
    axes = np.vstack([np.eye(3), -np.eye(3)])  # box frame
    normals = axes @ rot.T
    offsets = normals @ center + np.concatenate([half, half])
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    vertices = (corners * half) @ rot.T + center
    if rotation is None:
        normals = axes.copy()  # exact, no rounding from the product with the identity
    return ConvexSolid(normals, offsets, vertices, float(np.prod(size)), name="box")


def convex_from_planes(normals: ArrayLike, offsets: ArrayLike) -> ConvexSolid:
    """A solid from half-spaces ``normals @ x <= offsets`` (normals need not be unit length)."""
    from scipy.optimize import linprog
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    offsets = np.asarray(offsets, dtype=np.float64).reshape(-1)
    if len(normals) != len(offsets) or len(normals) < 4:
        raise InputError("a convex solid needs at least 4 planes, with one offset per normal")
    length = np.linalg.norm(normals, axis=1)
    if np.any(length == 0) or not np.all(np.isfinite(normals)) or not np.all(np.isfinite(offsets)):
        raise InputError("plane normals must be finite and non-zero")
    normals, offsets = normals / length[:, None], offsets / length
    # Chebyshev centre: the deepest interior point, needed by Qhull's half-space intersection.
    res = linprog(
        c=[0, 0, 0, -1],
        A_ub=np.hstack([normals, np.ones((len(normals), 1))]),
        b_ub=offsets,
        bounds=[(None, None)] * 3 + [(0, None)],
    )
    if res.status != 0 or res.x[3] <= 0:
        raise InputError("the planes do not enclose a bounded solid with an interior")
    inner = res.x[:3]
    hs = HalfspaceIntersection(np.hstack([normals, -offsets[:, None]]), inner)
    vertices = hs.intersections
    hull = ConvexHull(vertices)
    used = _incidence_counts(vertices, normals, offsets, 1e-9 * np.ptp(vertices, axis=0).max())[1] >= 3
    return ConvexSolid(normals[used], offsets[used], vertices[hull.vertices], float(hull.volume))


@dataclass(frozen=True, eq=False)
class MeshSolid(_Bounded):
    """A closed, consistently wound triangle mesh: any genus, one or several bodies.

    vertices: (m, 3) float64; triangles: (t, 3) int64, counter-clockwise seen from outside.
    volume: enclosed volume (> 0).
    """

    vertices: np.ndarray
    triangles: np.ndarray
    volume: float
    name: str = "mesh"

    @cached_property
    def manifold(self):
        """The mesh as a ``manifold3d.Manifold``; triangle ``t`` keeps face id ``t``."""
        return to_manifold(self.vertices, self.triangles, np.arange(len(self.triangles)))

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """(n,) bool: points inside (winding number along a ray > 0); ``tol`` is unused (points
        on the surface are measure-zero for random sites and ambiguous for given ones)."""
        return ray_winding(np.asarray(points, dtype=np.float64).reshape(-1, 3), self.vertices, self.triangles) > 0


def to_manifold(points: np.ndarray, triangles: np.ndarray, face_id: np.ndarray | None = None):
    """A ``manifold3d.Manifold`` of a closed triangle mesh (points (m, 3), triangles (t, 3)), each
    triangle tagged with ``face_id`` (t,) when given (ids survive booleans). manifold3d takes only
    writeable C-ordered float64 / uint64 arrays, hence the copies."""
    import manifold3d

    mesh = manifold3d.Mesh64(vert_properties=np.array(points, dtype=np.float64, order="C"),
                             tri_verts=np.array(triangles, dtype=np.uint64, order="C"),
                             face_id=None if face_id is None else np.array(face_id, dtype=np.uint64, order="C"))
    return manifold3d.Manifold(mesh)


def barycentric(points: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(..., 3) barycentric coordinates of ``points`` in triangles ``(a, b, c)`` (all (..., 3),
    broadcast), for points in (or projected onto) each triangle's plane."""
    v0, v1, r = b - a, c - a, points - a
    d00, d01, d11 = (v0 * v0).sum(-1), (v0 * v1).sum(-1), (v1 * v1).sum(-1)
    d20, d21 = (r * v0).sum(-1), (r * v1).sum(-1)
    den = d00 * d11 - d01 * d01
    w1 = (d11 * d20 - d01 * d21) / den
    w2 = (d00 * d21 - d01 * d20) / den
    return np.stack([1.0 - w1 - w2, w1, w2], axis=-1)


def open_edges(mesh) -> np.ndarray:
    """(k, 2) vertex pairs of the edges of a ``trimesh.Trimesh`` not shared by exactly two faces."""
    edges = np.sort(np.asarray(mesh.edges), axis=1)
    uniq, counts = np.unique(edges, axis=0, return_counts=True)
    return uniq[counts != 2]


def edge_report(mesh) -> str:
    """What keeps a ``trimesh.Trimesh`` from being closed: "" when every edge has exactly two faces,
    else the count of open edges (one face) and of edges shared by more than two faces (a
    non-manifold seam), with where the first one is."""
    edges = np.sort(np.asarray(mesh.edges), axis=1)
    uniq, counts = np.unique(edges, axis=0, return_counts=True)
    where = lambda e: np.asarray(mesh.vertices)[e[0]].round(6).tolist()  # noqa: E731
    open_, seams = uniq[counts == 1], uniq[counts > 2]
    parts = []
    if len(open_):
        parts.append(f"the mesh is not closed ({len(open_)} open edges, first near {where(open_[0])})")
    if len(seams):
        parts.append(f"{len(seams)} edges are shared by more than two faces (a non-manifold seam, first near "
                     f"{where(seams[0])})")
    return "; ".join(parts)


def repair_mesh(mesh):
    """Try to make a mesh (``TriangleMesh`` or ``trimesh.Trimesh``) a closed, consistently wound
    solid: merge coincident vertices, drop degenerate and duplicate faces, fill holes, make the
    winding consistent and outward, by trimesh. Returns (repaired ``TriangleMesh``, [what changed,
    in words]); the caller checks the result."""
    import trimesh

    from .trianglemesh import from_trimesh

    m = trimesh.Trimesh(np.array(mesh.vertices, float), np.array(mesh.faces), process=False)
    m.metadata.update(getattr(mesh, "metadata", {}))
    changes = []
    n_vertices, n_faces, n_open = len(m.vertices), len(m.faces), len(open_edges(m))
    m.merge_vertices()
    if len(m.vertices) < n_vertices:
        changes.append(f"merged {n_vertices - len(m.vertices)} coincident vertices")
    m.update_faces(m.nondegenerate_faces())
    m.update_faces(m.unique_faces())
    if len(m.faces) < n_faces:
        changes.append(f"dropped {n_faces - len(m.faces)} degenerate or duplicate faces")
    if len(open_edges(m)):
        before = len(m.faces)
        trimesh.repair.fill_holes(m)
        changes.append(f"filled holes with {len(m.faces) - before} faces ({n_open} open edges before, "
                       f"{len(open_edges(m))} after)")
    if not m.is_winding_consistent:
        trimesh.repair.fix_winding(m)
        changes.append("made the winding consistent")
    if m.is_watertight and m.volume < 0:
        m.invert()
        changes.append("turned the faces outward")
    if m.is_watertight and m.is_winding_consistent:
        from .intersect import solidity_report

        scale = float(np.linalg.norm(np.ptp(np.asarray(m.vertices), axis=0)))
        if solidity_report(np.asarray(m.vertices), np.asarray(m.faces), scale):
            union, joined = union_of_bodies(m)
            changes.append(f"replaced {joined} overlapping or nested bodies by their union")
            return union, changes
    return from_trimesh(m), changes


def union_of_bodies(mesh):
    """(the union of a ``trimesh.Trimesh``'s bodies (connected components, each a closed solid of
    its own) as a ``TriangleMesh``, how many bodies there were), by manifold3d."""
    import manifold3d

    from .trianglemesh import TriangleMesh

    bodies = mesh.split(only_watertight=False)
    parts = []
    for b in bodies:
        if b.volume < 0:
            b.invert()
        parts.append(to_manifold(b.vertices, b.faces))
    union = manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add).to_mesh64()
    out = TriangleMesh(np.asarray(union.vert_properties)[:, :3], np.asarray(union.tri_verts))
    return out, len(bodies)


def mesh_solid_from_trimesh(mesh) -> MeshSolid:
    """A ``MeshSolid`` from a closed ``trimesh.Trimesh``; raises ``InputError`` naming the open
    edges, an inconsistent winding or a mesh manifold3d rejects."""
    problem = edge_report(mesh)
    if problem:
        raise InputError(f"{problem}; --repair may fix it")
    if not mesh.is_winding_consistent:
        raise InputError("the mesh is not consistently wound (neighbouring faces disagree on which side is "
                         "out); --repair may fix it")
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    triangles = np.asarray(mesh.faces, dtype=np.int64)
    volume = float(mesh.volume)
    if volume < 0:
        triangles = triangles[:, ::-1].copy()
        volume = -volume
    if not volume > 0:
        raise InputError("the mesh encloses no volume")
    solid = MeshSolid(vertices, triangles, volume)
    import manifold3d

    status = solid.manifold.status()
    if status != manifold3d.Error.NoError:  # 4.0 prints it as "No error", 3.x as "Error.NoError"
        raise InputError(f"the mesh is not an oriented 2-manifold (manifold3d: {status})")
    from .intersect import solidity_report

    problem = solidity_report(vertices, triangles, solid.scale)
    if problem:
        raise InputError(f"{problem}; {_solidity_hint(problem)}")
    return solid


def _solidity_hint(problem: str) -> str:
    """What to do about a ``solidity_report`` problem: --repair makes the union of crossing or
    nested bodies; a body whose own surface crosses itself is for a modelling tool."""
    if problem.startswith("the surface crosses itself"):
        return ("--repair does not untangle a surface that crosses itself: fix those faces in a modelling tool "
                "(Blender: Mesh > Clean Up, or a boolean union with itself)")
    return "--repair replaces the bodies by their union"


COPLANAR_ANGLE = 1e-5  #: rad: facets whose normals agree this well (and whose planes do) are one face
COPLANAR_OFFSET = 1e-7  #: of the mesh size: the planes of one face lie this close
#: convex meshes with more face planes than this are cut by the mesh path: clipping by every plane
#: grows with their number, one boolean per cell does not (docs/benchmarks.md has the timings);
#: below it the plane path's exact polygons and convex hulls are worth its time
CONVEX_PATH_PLANES = 4096


#: closed meshes with at most this many vertices x triangles are checked against their own face
#: planes (numpy); larger ones, and any this check does not show convex, by Qhull's hull
OWN_PLANES_WORK = 20_000_000


def convex_from_trimesh(mesh: trimesh.Trimesh) -> ConvexSolid:
    """A solid from a closed convex ``trimesh.Trimesh`` or ``TriangleMesh``; raises ``InputError``
    if it is not one.

    Facets are merged into face planes within ``COPLANAR_ANGLE`` and ``COPLANAR_OFFSET`` of the
    mesh size: a float32 box's two triangles per side are then one plane, as they must be
    (near-duplicate clipping planes leave cells open)."""
    if edge_report(mesh):
        raise InputError(f"{edge_report(mesh)}; fracture needs a closed solid")
    convex, volume, hull_volume = convexity(mesh)
    if convex is None:
        raise InputError(
            f"the mesh is not convex (volume {volume:.6g}, convex hull {hull_volume:.6g}); "
            "use solid_from_trimesh for any closed mesh"
        )
    return convex


def convexity(mesh, rel_tol: float = 1e-6) -> tuple[ConvexSolid | None, float, float]:
    """(the solid, or None where the closed ``mesh`` is not convex; its volume; its hull's volume).

    A mesh that lies behind its own face planes (``own_face_planes``) is its own hull; any other is
    compared with Qhull's hull, and convex when the volumes agree to ``rel_tol``."""
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    size = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    volume = abs(float(mesh.volume))
    own = own_face_planes(vertices, faces, size) if len(vertices) * len(faces) <= OWN_PLANES_WORK else None
    if own is not None:
        normals, offsets = own
        corners = vertices[_incidence_counts(vertices, normals, offsets, COPLANAR_OFFSET * size)[0] >= 3]
        return ConvexSolid(normals, offsets, corners, volume, name="mesh"), volume, volume
    from scipy.spatial import ConvexHull

    hull = ConvexHull(vertices)
    if abs(hull.volume - volume) > rel_tol * hull.volume:
        return None, volume, float(hull.volume)
    # a convex surface is its hull's: the same area, around every inner point once. Bodies that
    # overlap can match the hull's volume by chance (a unit cube and its copy moved by (0.5, 0.3,
    # 0.2): 1 + 0.5 + 0.3 + 0.2 = 2, the hull's volume), never its area and winding too
    area = float(np.linalg.norm(cross(vertices[faces[:, 1]] - vertices[faces[:, 0]],
                                      vertices[faces[:, 2]] - vertices[faces[:, 0]]), axis=1).sum()) / 2.0
    inner = hull.points[hull.vertices].mean(axis=0)
    if abs(area - hull.area) > rel_tol * hull.area or abs(winding_number(vertices[faces], inner) - 1.0) >= 0.5:
        return None, volume, float(hull.volume)
    tri = hull.points[hull.simplices]
    area = 0.5 * np.linalg.norm(cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    normals, offsets = merge_coplanar(hull.equations[:, :3], -hull.equations[:, 3], area,
                                      hull.points[hull.vertices], size)
    return ConvexSolid(normals, offsets, vertices[hull.vertices], float(hull.volume), name="mesh"), volume, \
        float(hull.volume)


def own_face_planes(vertices: np.ndarray, faces: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The merged face planes ((k, 3) unit normals, (k,) offsets) of a closed triangle mesh that
    bounds a convex solid as it stands, else None (not convex, or not shown so here).

    vertices (v, 3) float64, faces (t, 3) int64 counter-clockwise seen from outside, size the
    mesh's length scale. The mesh is its own hull when every vertex is on or behind every
    triangle's plane (to ``COPLANAR_OFFSET`` of ``size``) and it winds once around a point inside
    (twice for a body duplicated in place, or a surface that covers its hull twice).
    Triangles of no area give no plane."""
    tri = vertices[faces]
    area_vectors = cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    doubled_area = np.linalg.norm(area_vectors, axis=1)
    flat = doubled_area <= 1e-12 * size * size
    normals = area_vectors[~flat] / doubled_area[~flat, None]
    offsets = np.einsum("ij,ij->i", normals, tri[~flat, 0])
    if not len(normals) or not _behind_all(vertices, normals, offsets, COPLANAR_OFFSET * size):
        return None
    if not abs(winding_number(tri, vertices.mean(axis=0)) - 1.0) < 0.5:  # the mean of hull points is inside
        return None
    return merge_coplanar(normals, offsets, 0.5 * doubled_area[~flat], vertices, size)


def _behind_all(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray, tol: float) -> bool:
    """Whether every point of ``points`` (p, 3) is at most ``tol`` in front of every plane
    (``normals`` (k, 3), ``offsets`` (k,)), stopping at the first piece of planes that one is not."""
    return all((support - offsets[lo:lo + len(support)]).max() <= tol
               for lo, support in _support_pieces(points, normals))


def _support_pieces(points: np.ndarray, normals: np.ndarray):
    """(first plane, (m,) max over ``points`` (p, 3) of n . x for the next m planes of ``normals``
    (k, 3)), in cache-sized pieces of planes: a whole (p, k) table runs several times slower, and
    would be gigabytes for a fine mesh."""
    transposed = np.ascontiguousarray(points.T)
    step = max(1, 131_072 // max(len(points), 1))
    for lo in range(0, len(normals), step):
        yield lo, (normals[lo:lo + step] @ transposed).max(axis=1)


def winding_number(tri: np.ndarray, point: np.ndarray) -> float:
    """How many times the closed surface of triangles ``tri`` (t, 3, 3), counter-clockwise seen from
    outside, winds around ``point`` (3,): its triangles' signed solid angles seen from there over
    4 pi (Van Oosterom and Strackee's formula)."""
    a, b, c = (tri[:, k] - point for k in range(3))
    la, lb, lc = (np.linalg.norm(v, axis=1) for v in (a, b, c))
    numerator = np.einsum("ij,ij->i", a, cross(b, c))
    denominator = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb
                   + np.einsum("ij,ij->i", b, c) * la)
    return float(2.0 * np.arctan2(numerator, denominator).sum() / (4.0 * np.pi))


def _incidence_counts(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray,
                      tol: float) -> tuple[np.ndarray, np.ndarray]:
    """((p,) how many of the planes (``normals`` (k, 3), ``offsets`` (k,)) each of ``points``
    (p, 3) lies on within ``tol``, (k,) how many points each plane carries), points taken a
    cache-sized piece at a time. A corner is on three planes or more; a face plane carries three
    corners or more (fewer: a redundant half-space)."""
    step = max(1, 131_072 // max(len(normals), 1))
    per_point, per_plane = [], np.zeros(len(normals), np.int64)
    for lo in range(0, len(points), step):
        on = np.abs(points[lo:lo + step] @ normals.T - offsets) <= tol
        per_point.append(on.sum(axis=1))
        per_plane += on.sum(axis=0)
    return np.concatenate(per_point) if per_point else np.zeros(0, np.int64), per_plane


def merge_coplanar(normals: np.ndarray, offsets: np.ndarray, areas: np.ndarray, points: np.ndarray,
                   size: float) -> tuple[np.ndarray, np.ndarray]:
    """Distinct face planes of facets with unit ``normals`` (f, 3), ``offsets`` (f,) and ``areas``
    (f,) on the boundary of the convex hull of ``points`` (m, 3): (k, 3) unit normals, (k,)
    offsets, in the order each plane's first facet comes.

    Facets are one plane when their normals agree to ``COPLANAR_ANGLE`` and their offsets to
    ``COPLANAR_OFFSET`` times ``size`` (neighbours in that 4-vector space, joined transitively); a
    plane's normal is its facets' area-weighted mean, its offset the farthest point along it, so no
    corner of the solid is cut off."""
    key = np.c_[normals, offsets * (COPLANAR_ANGLE / (COPLANAR_OFFSET * max(size, 1e-300)))]
    _, label = connected_labels(len(key), close_pairs(key, COPLANAR_ANGLE))
    _, order = np.unique(label, return_index=True)
    label = np.argsort(np.argsort(order))[label]  # planes numbered by their first facet
    k = label.max() + 1
    merged = np.stack([np.bincount(label, normals[:, j] * areas, minlength=k) for j in range(3)], axis=1)
    merged /= np.linalg.norm(merged, axis=1)[:, None]
    return merged, np.concatenate([support for _, support in _support_pieces(points, merged)])


def close_pairs(key: np.ndarray, radius: float) -> np.ndarray:
    """(p, 2) the pairs of rows of ``key`` (f, d) at most ``radius`` apart. Rows sorted along a
    direction no mesh's symmetry picks out are compared with the next, the one after, and so on
    while any pair is still within ``radius`` along it: few rounds for planes, which are far apart
    but for the ones that are one."""
    direction = np.resize(np.array([0.5377, 0.3089, 0.6813, 0.4033]), key.shape[1])
    along = key @ (direction / np.linalg.norm(direction))
    order = np.argsort(along, kind="stable")
    key, along = key[order], along[order]
    pairs = [np.empty((0, 2), np.int64)]
    for step in range(1, len(key)):
        i = np.flatnonzero(along[step:] - along[:-step] <= radius)
        if not len(i):
            break
        diff = key[i + step] - key[i]
        i = i[np.einsum("ij,ij->i", diff, diff) <= radius * radius]
        pairs.append(np.stack([order[i], order[i + step]], axis=1))
    return np.concatenate(pairs)


def solid_from_trimesh(mesh: trimesh.Trimesh) -> ConvexSolid | MeshSolid:
    """A convex closed mesh with at most ``CONVEX_PATH_PLANES`` face planes as a ``ConvexSolid``
    (exact planar cells), any other closed mesh as a ``MeshSolid`` (cells cut by a mesh boolean)."""
    convex = None if edge_report(mesh) else convexity(mesh)[0]
    if convex is None or len(convex.normals) > CONVEX_PATH_PLANES:
        return mesh_solid_from_trimesh(mesh)  # raises for a mesh that is not a closed solid
    return convex


def as_solid(solid):
    """Accept a ``ConvexSolid``, a ``MeshSolid``, a ``trimesh.Trimesh`` (convex or not), or a
    ``(normals, offsets)`` pair."""
    if isinstance(solid, (ConvexSolid, MeshSolid)):
        return solid
    if hasattr(solid, "vertices") and hasattr(solid, "faces") and hasattr(solid, "is_watertight"):
        return solid_from_trimesh(solid)
    if isinstance(solid, tuple) and len(solid) == 2:
        return convex_from_planes(*solid)
    raise InputError(
        f"cannot fracture a {type(solid).__name__}: pass usdfracture.Box(...), a trimesh.Trimesh, "
        "or a (normals, offsets) pair of half-spaces"
    )


def surface_triangles(solid) -> tuple[np.ndarray, np.ndarray]:
    """(points (p, 3), triangles (t, 3) wound outward) of a ``MeshSolid`` or ``ConvexSolid``."""
    if isinstance(solid, MeshSolid):
        return solid.vertices, solid.triangles
    from scipy.spatial import ConvexHull

    points = np.asarray(solid.vertices, np.float64)
    tris = ConvexHull(points).simplices.copy()
    a, b, c = points[tris[:, 0]], points[tris[:, 1]], points[tris[:, 2]]
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a - points.mean(axis=0)) < 0
    tris[inward] = tris[inward][:, ::-1]
    return points, tris


def shape_moments(solid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centroid (3,), spread (3,) ascending, axes (3, 3), columns) of a solid's volume: the
    eigen-decomposition of its covariance, the integral of (x - c)(x - c)^T over it over its volume,
    from exact integrals over its surface (a slab of thickness t spreads t^2 / 12 across itself)."""
    from .mass import polyhedra_mass_properties

    points, tris = surface_triangles(solid)
    volume, centroid, inertia = polyhedra_mass_properties(points, tris, np.zeros(len(tris), np.int64), 1,
                                                          points.mean(axis=0)[None])
    covariance = (0.5 * np.trace(inertia[0]) * np.eye(3) - inertia[0]) / volume[0]
    spread, axes = np.linalg.eigh(covariance)
    return centroid[0], spread, axes
