"""A closed triangle mesh as two arrays, with the few derived quantities the source pipeline reads.

USD prims (primitives and Mesh prims) become a ``TriangleMesh`` without importing trimesh, whose
import costs more than a whole 1 000-shard build; trimesh stays for what it is good at: reading
mesh files and repairing broken meshes (``from_trimesh`` at that border). The
attribute names match ``trimesh.Trimesh``'s, so the solid builders take either.
"""
from __future__ import annotations

import numpy as np

from .polygons import cross


class TriangleMesh:
    """vertices (v, 3) float64, faces (t, 3) int64 (counter-clockwise seen from outside);
    metadata: a dict carried along (``corner_st`` (t, 3, 2): texture coordinates per corner)."""

    def __init__(self, vertices, faces, metadata: dict | None = None):
        self.vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        self.faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        self.metadata = dict(metadata or {})

    def copy(self) -> TriangleMesh:
        return TriangleMesh(self.vertices.copy(), self.faces.copy(),
                            {k: np.copy(v) if isinstance(v, np.ndarray) else v for k, v in self.metadata.items()})

    def invert(self) -> None:
        """Turn the mesh inside out (every face's corners reversed)."""
        self.faces = self.faces[:, ::-1].copy()

    @property
    def triangles(self) -> np.ndarray:
        """(t, 3, 3) corner points of every face."""
        return self.vertices[self.faces]

    @property
    def triangles_center(self) -> np.ndarray:
        """(t, 3) centroids of the faces."""
        return self.triangles.mean(axis=1)

    @property
    def area_vectors(self) -> np.ndarray:
        """(t, 3) face normals scaled by twice the face areas."""
        tri = self.triangles
        return cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])

    @property
    def face_normals(self) -> np.ndarray:
        """(t, 3) unit normals of the faces (zero for degenerate faces)."""
        a = self.area_vectors
        length = np.linalg.norm(a, axis=1)
        return a / np.where(length > 0, length, 1.0)[:, None]

    @property
    def vertex_normals(self) -> np.ndarray:
        """(v, 3) unit normals at the vertices: the face normals around each, weighted by the face's
        angle at the vertex."""
        tri = self.triangles
        normals = self.face_normals
        out = np.zeros_like(self.vertices)
        for k in range(3):
            u = tri[:, (k + 1) % 3] - tri[:, k]
            w = tri[:, (k + 2) % 3] - tri[:, k]
            cos = (u * w).sum(1) / np.maximum(np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1), 1e-300)
            angle = np.arccos(np.clip(cos, -1.0, 1.0))
            np.add.at(out, self.faces[:, k], normals * angle[:, None])
        length = np.linalg.norm(out, axis=1)
        return out / np.where(length > 0, length, 1.0)[:, None]

    @property
    def edges(self) -> np.ndarray:
        """(3t, 2) directed edges of every face, in face order."""
        return self.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)

    @property
    def is_watertight(self) -> bool:
        """Every edge is shared by exactly two faces."""
        _, counts = np.unique(np.sort(self.edges, axis=1), axis=0, return_counts=True)
        return bool(len(counts)) and bool(np.all(counts == 2))

    @property
    def is_winding_consistent(self) -> bool:
        """Every edge two faces share is run in opposite directions by them."""
        edges = self.edges
        _, inverse, counts = np.unique(np.sort(edges, axis=1), axis=0, return_inverse=True, return_counts=True)
        shared = counts[inverse.reshape(-1)] == 2
        directed = edges[shared]
        return len(np.unique(directed, axis=0)) == len(directed)

    @property
    def volume(self) -> float:
        """Signed enclosed volume (positive for outward faces of a closed mesh)."""
        tri = self.triangles
        return float(np.einsum("ij,ij->", tri[:, 0], cross(tri[:, 1], tri[:, 2])) / 6.0)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) lowest and highest corner of the axis-aligned box."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])


def from_trimesh(mesh) -> TriangleMesh:
    """A ``TriangleMesh`` of a ``trimesh.Trimesh`` (or anything with vertices, faces, metadata)."""
    return TriangleMesh(mesh.vertices, mesh.faces, getattr(mesh, "metadata", None))


def box(size: float = 1.0) -> TriangleMesh:
    """A cube of edge ``size`` centred on the origin: 8 corners, 12 outward triangles."""
    corners = (np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float) - 0.5) * size
    faces = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
             [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    return TriangleMesh(corners, faces)


def revolve(profile: np.ndarray, sections: int) -> TriangleMesh:
    """The closed surface swept by ``profile`` (k, 2) of (radius, z) points around the Z axis in
    ``sections`` steps. The profile runs from a point on the axis (radius 0) down to another; the
    points between have positive radius and become rings, the two ends single vertices."""
    profile = np.asarray(profile, dtype=np.float64)
    ring_r, ring_z = profile[1:-1, 0], profile[1:-1, 1]
    angle = 2.0 * np.pi * np.arange(sections) / sections
    rings = np.stack([ring_r[:, None] * np.cos(angle), ring_r[:, None] * np.sin(angle),
                      np.broadcast_to(ring_z[:, None], (len(ring_r), sections))], axis=-1).reshape(-1, 3)
    top, bottom = 0, len(rings) + 1
    vertices = np.vstack([[0.0, 0.0, profile[0, 1]], rings, [0.0, 0.0, profile[-1, 1]]])
    j = np.arange(sections)
    nxt = (j + 1) % sections
    ring = lambda r, k: 1 + r * sections + k  # noqa: E731  (vertex of ring r, step k)
    faces = [np.c_[np.full(sections, top), ring(0, j), ring(0, nxt)]]
    for r in range(len(ring_r) - 1):
        a, b, c, d = ring(r, j), ring(r, nxt), ring(r + 1, j), ring(r + 1, nxt)
        faces += [np.c_[a, c, d], np.c_[a, d, b]]
    last = len(ring_r) - 1
    faces.append(np.c_[np.full(sections, bottom), ring(last, nxt), ring(last, j)])
    return TriangleMesh(vertices, np.vstack(faces))


def uv_sphere(rows: int, sections: int) -> TriangleMesh:
    """A unit sphere: ``rows`` bands of latitude, ``sections`` of longitude."""
    theta = np.pi * np.arange(rows + 1) / rows
    return revolve(np.c_[np.sin(theta), np.cos(theta)], sections)


def capsule(height: float, rows: int, sections: int) -> TriangleMesh:
    """Two unit hemispheres ``height`` apart (centres at +-height / 2) joined by a cylinder;
    ``rows`` (even) bands of latitude over both hemispheres."""
    half_rows = max(1, rows // 2)
    theta = 0.5 * np.pi * np.arange(half_rows + 1) / half_rows
    top = np.c_[np.sin(theta), np.cos(theta) + height / 2.0]
    bottom = np.c_[np.sin(theta[::-1]), -np.cos(theta[::-1]) - height / 2.0]
    return revolve(np.vstack([top, bottom]), sections)


def cylinder(height: float, sections: int) -> TriangleMesh:
    """A unit-radius cylinder from z = -height / 2 to +height / 2, its caps fanned from their centres."""
    h = height / 2.0
    return revolve([[0.0, h], [1.0, h], [1.0, -h], [0.0, -h]], sections)


def cone(height: float, sections: int) -> TriangleMesh:
    """A unit-radius cone, apex at z = +height / 2, base at -height / 2."""
    h = height / 2.0
    return revolve([[0.0, h], [1.0, -h], [0.0, -h]], sections)
