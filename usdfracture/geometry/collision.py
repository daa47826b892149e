"""Convex decomposition of non-convex shards: the colliders a stage carries explicitly.

A shard cut from a non-convex mesh is a convex Voronoi cell intersected with the mesh, so its
concavity comes only from the source surface, and the hull of any piece of it stays inside its
cell: decomposition hulls never reach into a neighbouring cell's shards.

``convex_pieces`` splits a shard recursively by the plane through the middle of its bounding box,
across its longest side (manifold3d ``split_by_plane``), until each piece's convex hull exceeds
the piece's volume by at most ``max_excess``. It was chosen against CoACD and V-HACD by
``usdfracture bench --only meshes`` (docs/benchmarks.md has the figures): as few hulls, far
faster, and unlike V-HACD's voxel hulls they always cover the whole shard.
"""
from __future__ import annotations

import numpy as np

from .solids import to_manifold

MAX_EXCESS = 0.1  #: a piece is convex enough when hull volume <= (1 + MAX_EXCESS) * its volume
MAX_DEPTH = 6  #: at most 2**MAX_DEPTH pieces per shard


def convex_pieces(points: np.ndarray, triangles: np.ndarray, *, max_excess: float = MAX_EXCESS,
                  max_depth: int = MAX_DEPTH) -> list:
    """Convex hulls covering a closed triangle mesh: a list of (k, 3) float64 hull vertices.

    points: (m, 3) float64; triangles: (t, 3) int, outward wound.
    The union of the hulls contains the mesh; each hull exceeds its piece by <= ``max_excess``
    of the piece's volume unless ``max_depth`` splits were reached first.
    """
    solid = to_manifold(points, triangles)
    if solid.is_empty():
        return [np.asarray(points, dtype=np.float64)]
    floor = 1e-9 * solid.volume()
    hulls = []
    todo = [(solid, 0)]
    while todo:
        piece, depth = todo.pop()
        hull = piece.hull()
        if depth >= max_depth or hull.volume() <= (1.0 + max_excess) * piece.volume():
            hulls.append(np.asarray(hull.to_mesh64().vert_properties, dtype=np.float64)[:, :3])
            continue
        lo, hi = (np.asarray(b, dtype=np.float64) for b in _bounds(piece))
        axis = int(np.argmax(hi - lo))
        normal = np.eye(3)[axis]
        halves = piece.split_by_plane(normal.tolist(), float((lo[axis] + hi[axis]) / 2))
        for half in reversed(halves):
            for part in sorted(half.decompose(), key=lambda m: -m.volume()):
                if part.volume() > floor:
                    todo.append((part, depth + 1))
    return hulls


def _bounds(piece):
    box = piece.bounding_box()
    return box[:3], box[3:]


def hull_quality(points: np.ndarray, triangles: np.ndarray, hulls: list) -> tuple[float, float]:
    """(excess, coverage) of collider ``hulls`` (each (k, 3) points) for a closed triangle mesh:
    excess = (volume of the union of the hulls - mesh volume) / mesh volume (0 for an exact
    decomposition); coverage = the fraction of the mesh's volume inside the hulls (1: nothing of it
    is left without a collider)."""
    import manifold3d

    mesh = to_manifold(points, triangles)
    union = manifold3d.Manifold.batch_boolean(
        [manifold3d.Manifold.hull_points(np.asarray(h, dtype=np.float64)) for h in hulls], manifold3d.OpType.Add)
    return union.volume() / mesh.volume() - 1.0, (union ^ mesh).volume() / mesh.volume()
