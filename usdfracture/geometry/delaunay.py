"""The Delaunay tetrahedra of a point set, from one of two engines.

- ``qhull``: SciPy's Qhull, always installed. Floating point with merged facets: the tetrahedra of
  co-spherical points can be flat, and their circumcentres come from the merged facet's hyperplane
  (``Tetrahedra.equations``).
- ``tetgen``: TetGen through the optional ``tetgen`` package (``pip install usdfracture[tetgen]``;
  TetGen itself is AGPL-3.0 or commercial, which is why it is not a default dependency). Exact
  predicates with symbolic perturbation; several times faster than Qhull (docs/benchmarks.md).
  It gives no facet hyperplanes, so a triangulation with a flat
  tetrahedron, or one where TetGen merged duplicate points, is made again by Qhull (which reports
  duplicates by index).

The engine is a parameter (``engine=``: ``auto``, the default, is TetGen when installed; ``qhull`` or
``tetgen``), resolved once by ``resolve_engine``. Both give the same tetrahedra for points in general
position, but in another order, so the cells' vertices and faces are numbered differently (the same
geometry to rounding): the engine a fracture's cells came from (``Fracture.delaunay``) is part of
what a build records.
"""
from __future__ import annotations

import importlib.util
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .polygons import sort_with_index
from .threads import map_ranges, ranges

ENGINES = ("auto", "qhull", "tetgen")  #: what ``engine=`` takes
_SENTINEL_BOX_QUADS = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]])
#: (12, 3) int32: a closed surface through the 8 sentinels (``voronoi.sentinels``: corner
#: 4 (x > 0) + 2 (y > 0) + (z > 0)), each side of their box as two triangles counter-clockwise seen
#: from outside; not always their hull (the box is jittered), which TetGen's Delaunay mode ignores
SENTINEL_BOX_TRIANGLES = np.concatenate([_SENTINEL_BOX_QUADS[:, [0, 1, 2]],
                                         _SENTINEL_BOX_QUADS[:, [0, 2, 3]]]).astype(np.int32)


@dataclass(frozen=True)
class Tetrahedra:
    """A Delaunay tetrahedralisation of ``points`` (n, 3).

    simplices: (t, 4) int64 point indices. neighbors: (t, 4) int64, ``neighbors[i, k]`` is the
    tetrahedron across the face opposite ``simplices[i, k]`` (-1: none, on the hull).
    equations: (t, 5) the lifted facet hyperplanes (Qhull only, else None) and paraboloid_scale
    their scale, for the circumcentres of flat tetrahedra. coplanar: (k, 3) Qhull's points left
    out as duplicates (point, facet, nearest vertex); empty from TetGen. engine: ``qhull`` or
    ``tetgen``.
    """

    simplices: np.ndarray
    neighbors: np.ndarray
    equations: np.ndarray | None
    paraboloid_scale: float
    coplanar: np.ndarray
    engine: str


def resolve_engine(engine: str = "auto") -> str:
    """The engine ``engine`` (one of ``ENGINES``) stands for here: ``qhull`` or ``tetgen``, ``auto``
    being TetGen when it is installed. InputError for any other name, or ``tetgen`` not installed."""
    choice = str(engine).strip().lower()
    if choice not in ENGINES:
        raise InputError(f"Delaunay engine {engine!r} is not one of {', '.join(ENGINES)}")
    have_tetgen = importlib.util.find_spec("tetgen") is not None
    if choice == "tetgen" and not have_tetgen:
        raise InputError("the tetgen Delaunay engine is not installed (pip install 'usdfracture[tetgen]')")
    if choice == "auto":
        return "tetgen" if have_tetgen else "qhull"
    return choice


def triangulate(points: np.ndarray, engine: str) -> Tetrahedra | None:
    """Delaunay tetrahedra of ``points`` (n, 3) float64, whose last 8 enclose the others (the
    Voronoi sentinels), by ``engine`` (``qhull`` or ``tetgen``, as ``resolve_engine`` gives).
    TetGen returns None where its result cannot stand in for Qhull's (duplicate points merged, or
    no mesh made)."""
    if engine == "tetgen":
        return _tetgen(points)
    return qhull(points)


def qhull(points: np.ndarray) -> Tetrahedra:
    from scipy.spatial import Delaunay

    tri = Delaunay(points)
    return Tetrahedra(tri.simplices.astype(np.int64), tri.neighbors.astype(np.int64), tri.equations,
                      float(tri.paraboloid_scale), tri.coplanar, "qhull")


def _tetgen(points: np.ndarray) -> Tetrahedra | None:
    """TetGen's Delaunay tetrahedra (no boundary, no quality refinement), or None when it merged
    duplicate points (its indices would then no longer be the caller's)."""
    import tetgen

    # the wrapper needs a surface, which plain Delaunay mode ignores (SciPy's hull would cost its import)
    surface = SENTINEL_BOX_TRIANGLES + np.int32(len(points) - 8)
    try:
        mesher = tetgen.TetGen(points, surface)
        nodes, elements, *_ = mesher.tetrahedralize(plc=False, quality=False, zeroindex=True, nofacewritten=True,
                                                    quiet=True, nowarning=True)
    except RuntimeError:  # it made no mesh
        return None
    if len(nodes) != len(points):
        return None
    simplices = np.sort(elements.astype(np.int64), axis=1)
    return Tetrahedra(simplices, neighbors_of(simplices, len(points)), None, 1.0,
                      np.empty((0, 3), np.int64), "tetgen")


def neighbors_of(simplices: np.ndarray, n_points: int) -> np.ndarray:
    """(t, 4) the tetrahedron across each face (-1 on the hull) of ``simplices`` (t, 4) int64, each
    row ascending; the face opposite slot k is the other three points. Faces are matched by
    sorting keys of their three points, made in cache-sized pieces."""
    t = len(simplices)
    if float(n_points) ** 3 < 2.0**62:
        def keys(t0: int, t1: int) -> np.ndarray:  # (4 (t1 - t0),) one key per face, slot-major per tetrahedron
            a, b, c, d = (simplices[t0:t1, k] for k in range(4))
            ab = a * n_points + b
            key = np.empty((t1 - t0, 4), np.int64)
            key[:, 0] = (b * n_points + c) * n_points + d
            key[:, 1] = (a * n_points + c) * n_points + d
            key[:, 2] = ab * n_points + d
            key[:, 3] = ab * n_points + c
            return key.reshape(-1)

        key = np.concatenate(map_ranges(keys, ranges(t, 16_384)))
        sorted_key, order = sort_with_index(key, np.arange(len(key)), stable=False)  # a pair in either order
        same = sorted_key[1:] == sorted_key[:-1]
    else:  # keys would overflow int64: sort the points themselves
        faces = np.stack([simplices[:, [1, 2, 3]], simplices[:, [0, 2, 3]], simplices[:, [0, 1, 3]],
                          simplices[:, [0, 1, 2]]], axis=1).reshape(-1, 3)
        order = np.lexsort((faces[:, 2], faces[:, 1], faces[:, 0]))
        f = faces[order]
        same = np.all(f[1:] == f[:-1], axis=1)
    pair = np.flatnonzero(same)
    neighbors = np.full(4 * t, -1, np.int64)
    a, b = order[pair], order[pair + 1]
    neighbors[a] = b // 4
    neighbors[b] = a // 4
    return neighbors.reshape(t, 4)
