"""Convex solids as intersections of half-spaces: boxes, oriented boxes, convex meshes and plane sets.

A ``ConvexSolid`` is the domain the Voronoi cells are clipped to. It is stored as outward unit
normals ``normals`` (k, 3) and offsets ``offsets`` (k,), the solid being ``normals @ x <= offsets``,
together with its corner ``vertices`` (m, 3). All lengths are in the solid's own units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError


@dataclass(frozen=True, eq=False)
class ConvexSolid:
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

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounds, min then max."""
        return np.array([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    @property
    def scale(self) -> float:
        """Length of the bounding-box diagonal: the model size every tolerance is scaled by."""
        lo, hi = self.bounds
        return float(np.linalg.norm(hi - lo))

    def signed_distance_bound(self, points: np.ndarray) -> np.ndarray:
        """(n,) max over planes of ``n.x - d``: <= 0 inside, > 0 outside (exact distance off faces)."""
        points = np.asarray(points, dtype=np.float64)
        return (points @ self.normals.T - self.offsets).max(axis=1)

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """(n,) bool: points inside or within ``tol`` of the solid."""
        return self.signed_distance_bound(points) <= tol


def Box(size=(1.0, 1.0, 1.0), center=(0.0, 0.0, 0.0), rotation=None) -> ConvexSolid:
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


def convex_from_planes(normals, offsets) -> ConvexSolid:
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
    used = _used_planes(normals, offsets, vertices, 1e-9 * np.ptp(vertices, axis=0).max())
    return ConvexSolid(normals[used], offsets[used], vertices[hull.vertices], float(hull.volume))


def convex_from_trimesh(mesh, *, tol: float = 1e-9) -> ConvexSolid:
    """A solid from a closed convex ``trimesh.Trimesh``; raises ``InputError`` if it is not one.

    tol: relative tolerance (of the mesh size) for coplanarity and for the convexity test.
    """
    from scipy.spatial import ConvexHull

    if not mesh.is_watertight:
        raise InputError("the mesh is not closed (watertight); fracture needs a closed solid")
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    hull = ConvexHull(vertices)
    size = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    volume = abs(float(mesh.volume))
    if abs(hull.volume - volume) > 1e-6 * hull.volume:
        raise InputError(
            f"the mesh is not convex (volume {volume:.6g}, convex hull {hull.volume:.6g}); "
            "only convex solids can be fractured so far"
        )
    normals, offsets = _merge_coplanar(hull.equations, tol * size)
    solid = ConvexSolid(normals, offsets, vertices[hull.vertices], float(hull.volume), name="mesh")
    return solid


def _merge_coplanar(equations: np.ndarray, tol: float):
    """Distinct planes of Qhull facet ``equations`` (t, 4): (k, 3) unit normals and (k,) offsets.

    Facets of one face plane carry the same equation to rounding, so they are grouped by the
    equation quantised to 1e-9 (normals) and ``tol`` (offsets); the first facet of a group stands
    for it.
    """
    normals = equations[:, :3]
    offsets = -equations[:, 3]
    key = np.hstack([np.round(normals / 1e-9), np.round(offsets / max(tol, 1e-300))[:, None]])
    _, first = np.unique(key, axis=0, return_index=True)
    keep = np.sort(first)
    return normals[keep].copy(), offsets[keep].copy()


def _used_planes(normals, offsets, vertices, tol) -> np.ndarray:
    """(k,) bool: planes that carry at least three corners (redundant half-spaces are dropped)."""
    touching = np.abs(vertices @ normals.T - offsets) <= tol
    return touching.sum(axis=0) >= 3


def as_solid(solid) -> ConvexSolid:
    """Accept a ``ConvexSolid``, a ``trimesh.Trimesh``, or a ``(normals, offsets)`` pair."""
    if isinstance(solid, ConvexSolid):
        return solid
    if hasattr(solid, "vertices") and hasattr(solid, "faces") and hasattr(solid, "is_watertight"):
        return convex_from_trimesh(solid)
    if isinstance(solid, tuple) and len(solid) == 2:
        return convex_from_planes(*solid)
    raise InputError(
        f"cannot fracture a {type(solid).__name__}: pass usdfracture.Box(...), a trimesh.Trimesh, "
        "or a (normals, offsets) pair of half-spaces"
    )
