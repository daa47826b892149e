"""Where a point on the source surface lies on the source mesh, and what the source says there:
its interpolated vertex normals (smooth meshes) and texture coordinates."""
from __future__ import annotations

import numpy as np

from .solids import MeshSolid, barycentric


def surface_locator(mesh, solid):
    """locate(points (n, 3), surface_ids (n,)) -> (triangle (n,), weights (n, 3)): the triangle of
    ``mesh`` (in the shards' frame) holding each point on the source surface, and the point's
    barycentric weights in it.

    For a ``MeshSolid`` the surface id is the triangle itself. For a ``ConvexSolid`` it is a solid
    plane: the mesh triangles on that plane are the candidates, and the one holding the point
    (largest smallest barycentric coordinate) is used."""
    tris = np.asarray(mesh.triangles)  # (t, 3, 3)

    if isinstance(solid, MeshSolid):
        def locate(points, triangles):
            wts = barycentric(points, tris[triangles, 0], tris[triangles, 1], tris[triangles, 2])
            return triangles, np.clip(wts, 0.0, 1.0)

        return locate
    centres = tris.mean(axis=1)
    tri_normals = np.asarray(mesh.face_normals)
    plane_of_tri = np.empty(len(tris), np.int64)
    for lo in range(0, len(tris), 4096):
        fit = tri_normals[lo : lo + 4096] @ solid.normals.T
        fit -= np.abs(centres[lo : lo + 4096] @ solid.normals.T - solid.offsets) / solid.scale
        plane_of_tri[lo : lo + 4096] = np.argmax(fit, axis=1)
    order = np.argsort(plane_of_tri, kind="stable")
    starts = np.searchsorted(plane_of_tri[order], np.arange(len(solid.normals) + 1))

    def locate(points, planes):
        tri = np.empty(len(points), np.int64)
        wts = np.empty((len(points), 3))
        for k in np.unique(planes):
            at = np.flatnonzero(planes == k)
            cand = order[starts[k] : starts[k + 1]]
            if len(cand) == 0:
                cand = np.arange(len(tris))
            bary = barycentric(points[at][:, None, :], tris[cand, 0][None], tris[cand, 1][None],
                               tris[cand, 2][None])  # (p, m, 3)
            best = np.argmax(bary.min(axis=2), axis=1)
            tri[at] = cand[best]
            wts[at] = np.clip(bary[np.arange(len(at)), best], 0.0, 1.0)
        return tri, wts

    return locate


def interpolated_normals(locate, mesh):
    """normals(points, face_normals, surface_ids) -> (n, 3): the mesh's vertex normals interpolated
    at the points (the face normals are not needed)."""
    vertex_normals = np.asarray(mesh.vertex_normals)[np.asarray(mesh.faces)]  # (t, 3, 3)

    def normals(points, face_normals, surface_ids):
        tri, wts = locate(points, surface_ids)
        n = np.einsum("pi,pij->pj", wts, vertex_normals[tri])
        return n / np.linalg.norm(n, axis=1)[:, None]

    return normals


def interpolated_st(locate, corner_st: np.ndarray):
    """st(points, surface_ids) -> (n, 2): texture coordinates ``corner_st`` (t, 3, 2), given at the
    corners of each mesh triangle, interpolated at the points."""

    def st(points, surface_ids):
        tri, wts = locate(points, surface_ids)
        return np.einsum("pi,pij->pj", wts, corner_st[tri])

    return st
