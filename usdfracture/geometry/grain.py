"""Grain: Voronoi cells stretched along a direction (wood), still an exact planar tiling.

The Voronoi diagram of a solid in a scaled metric is the ordinary diagram of the solid squeezed along
the grain by the ratio, stretched back: an affine map sends planes to planes, so every cell stays a
convex polyhedron (or a clipped one), neighbours still share their faces vertex for vertex, and the
cells tile the solid exactly. Sites are drawn in the squeezed solid (a uniform distribution stays
uniform) or, when given, squeezed with it; the cells come out about ``ratio`` times longer along
the grain than across it.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np

from ..errors import InputError
from .shards import Fracture, ShardFaces
from .solids import ConvexSolid, MeshSolid, shape_moments


def grain_map(direction: np.ndarray, ratio: float) -> np.ndarray:
    """(3, 3) the map that squeezes space by ``ratio`` along the unit ``direction`` (3,): x ->
    x + (1 / ratio - 1) (x . d) d."""
    d = np.asarray(direction, np.float64).reshape(3)
    length = float(np.linalg.norm(d))
    if not np.isfinite(length) or length == 0:
        raise InputError(f"--grain must be a direction (three numbers, not all 0), got {direction!r}")
    d = d / length
    return np.eye(3) + (1.0 / ratio - 1.0) * np.outer(d, d)


def longest_axis(solid) -> np.ndarray:
    """(3,) unit: the solid's own longest axis (a plank's grain at any angle), the principal axis of
    its volume's widest spread (``solids.shape_moments``), snapped to a coordinate axis within 1e-9
    (so an axis-aligned box keeps its exact faces)."""
    _, _, axes = shape_moments(solid)
    axis = axes[:, 2]
    k = int(np.argmax(np.abs(axis)))
    return np.eye(3)[k] if abs(axis[k]) > 1.0 - 1e-9 else axis / np.linalg.norm(axis)


def mapped_solid(solid, matrix: np.ndarray):
    """``solid`` (a ``ConvexSolid`` or ``MeshSolid``) under the linear map ``matrix`` (3, 3)."""
    det = float(np.linalg.det(matrix))
    if isinstance(solid, MeshSolid):
        return MeshSolid(solid.vertices @ matrix.T, solid.triangles, solid.volume * det, name=solid.name)
    inverse_t = np.linalg.inv(matrix).T
    normals = solid.normals @ inverse_t.T  # n . x <= c with x = M^-1 y: (M^-T n) . y <= c
    scale = np.linalg.norm(normals, axis=1)
    axis_aligned = np.all(np.count_nonzero(solid.normals, axis=1) == 1) and np.count_nonzero(
        matrix - np.diag(np.diag(matrix))) == 0
    if axis_aligned:  # a box squeezed along an axis stays a box: its normals exact
        normals = solid.normals.copy()
    else:
        normals = normals / scale[:, None]
    return ConvexSolid(normals, solid.offsets / scale, solid.vertices @ matrix.T, solid.volume * det, name=solid.name)


class MappedFracture(Fracture):
    """A fracture of a mapped solid (``mapped_solid``) carried back by ``matrix`` (3, 3): the same
    faces and numbering, every vertex and site mapped, the mass properties those of the mapped
    vertices; ``solid`` the original one; grain: the direction the map squeezed, if any."""

    def __init__(self, base: Fracture, matrix: np.ndarray, solid, grain: np.ndarray | None = None):
        self.base = base
        self._sites_of(base)
        self.grain = grain
        self.solid = solid
        self.matrix = np.asarray(matrix, np.float64)
        self.sites = base.sites @ self.matrix.T
        self.vertices = base.vertices @ self.matrix.T
        self.site_of_shard = base.site_of_shard

    @cached_property
    def faces(self) -> ShardFaces:
        return self.base.faces

    @property
    def convex(self) -> np.ndarray:
        return self.base.convex  # an affine map keeps a convex shard convex and a concave one concave

    def collision_hulls(self, i: int) -> list:
        return [h @ self.matrix.T for h in self.base.collision_hulls(i)]
