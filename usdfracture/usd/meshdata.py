"""What each shard Mesh stores, for all shards at once, as flat arrays sliced by shard: points,
faces, extents, normals, texture coordinates, which faces are cut, and the mass properties of the
points as stored. Pure numpy; ``author`` turns it into specs.

Normals: a shard whose faces are all flat (cut faces, and a flat source's surface) stores one
normal per face (``uniform``); one with smooth source faces stores its corners' normals indexed
(``faceVarying``, each distinct value once). Texture coordinates are indexed faceVarying: cut faces
box-projected (the normal's dominant axis dropped, scaled by the solid's size), the source's own
interpolated on its surface. Indexing keeps repeated values out of the stage, which asset
validators flag and which cost bytes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.dedup import indexed
from ..geometry.mass import polyhedra_mass_properties
from ..geometry.polygons import polygon_of_slot, unit_normals
from ..geometry.shards import Fracture, shard_vertices


@dataclass(frozen=True)
class Primvar:
    """A primvar of every shard, flat: ``values`` (v, k) float32 with ``value_start`` (n + 1,) per
    shard; ``indices`` (m,) int32 per face-vertex slot into its shard's own values (-1 where a
    shard stores one value per face instead); ``face_indices`` (f,) int32 per face into its
    shard's values where it stores one per face (-1 elsewhere; None for a face-varying primvar)."""

    values: np.ndarray
    value_start: np.ndarray
    indices: np.ndarray
    face_indices: np.ndarray | None = None


@dataclass(frozen=True)
class MeshData:
    """Every shard's Mesh data. n shards, f faces (incidences), m face-vertex slots.

    points: (p, 3) float32 with ``point_start`` (n + 1,); counts: (f,) int32 with ``face_start``
    (n + 1,); indices: (m,) int32 into each shard's own points, sliced by ``face_start`` through
    ``slot_start`` (f + 1,) offsets; extents: (n, 2, 3) float32; is_cut: (f,) bool; normals, st:
    ``Primvar``; uniform_normals: (n,) bool, which shards store one normal per face; volume (n,),
    com (n, 3), inertia_unit (n, 3, 3): mass properties of the float32 points at unit density;
    surface_material: (f,) int the source's own material of each surface face (an index into
    ``Source.surface_materials``; -1: the prim's, and on cut faces), None when the source binds
    none to its faces.
    """

    points: np.ndarray
    point_start: np.ndarray
    counts: np.ndarray
    face_start: np.ndarray
    slot_start: np.ndarray
    indices: np.ndarray
    extents: np.ndarray
    is_cut: np.ndarray
    normals: Primvar
    st: Primvar
    uniform_normals: np.ndarray
    volume: np.ndarray
    com: np.ndarray
    inertia_unit: np.ndarray
    surface_material: np.ndarray | None = None


def mesh_data(fr: Fracture, source, a: int = 0, b: int | None = None) -> MeshData:
    """The ``MeshData`` of shards a .. b - 1 (default all) of a fracture of ``source`` (a
    ``source.Source``: its smooth normals and texture coordinates), numbered from 0."""
    b = len(fr) if b is None else b
    n = b - a
    faces, verts = fr.faces, fr.shard_vertices
    if (a, b) != (0, len(fr)):
        verts = verts.block(a, b, faces.offsets[faces.shard_start[a]], faces.offsets[faces.shard_start[b]])
        faces = faces.block(a, b)
    if fr.stored_vertex_map is not None:  # points that are one in float32 are stored once
        faces = faces.welded(fr.stored_vertex_map)
        verts = shard_vertices(faces, len(fr.vertices), n)
        _refuse([i for i in unstorable_shards(fr) if a <= i < b])  # computed once per fracture
    v64 = fr.vertices
    slot_face = polygon_of_slot(faces.offsets)
    face_normal = unit_normals(v64, faces.offsets, faces.vertex_ids)  # outward for its shard
    is_cut = faces.is_cut
    smooth_face = ~is_cut & bool(source.smooth)
    slot_normal = face_normal[slot_face]
    surface_slot = smooth_face[slot_face]
    if surface_slot.any():
        slot_normal[surface_slot] = source.surface_normals(
            v64[faces.vertex_ids[surface_slot]], slot_normal[surface_slot], faces.surface_id[slot_face[surface_slot]])
    plane_normal = face_normal
    if faces.region is not None:  # refined cut faces: smooth across each planar face, creased between
        slot_normal, plane_normal, rough = _region_normals(v64, faces, slot_face, slot_normal, face_normal,
                                                           fr.region_normals)
        smooth_face = smooth_face | rough
    uniform = np.bincount(faces.shard, smooth_face, minlength=n) == 0
    normals = _normals(face_normal, slot_normal, faces, slot_face, uniform, n)
    st = _texture_coordinates(faces, fr.solid.bounds, source, plane_normal, slot_face, v64)
    points = v64[verts.vertex_ids].astype(np.float32)
    extents = np.stack([np.minimum.reduceat(points, verts.start[:-1]), np.maximum.reduceat(points, verts.start[:-1])], 1) \
        if n else np.zeros((0, 2, 3), np.float32)
    tris, tri_face = faces.triangles()
    vol, com, inertia = polyhedra_mass_properties(v64.astype(np.float32).astype(np.float64), tris,
                                                  faces.shard[tri_face], n, fr.sites[fr.site_of_shard[a:b]])
    material = None
    if getattr(source, "surface_materials", None):
        material = np.full(len(faces), -1, np.int64)
        surface = np.flatnonzero(~is_cut)
        centre = np.stack([np.bincount(slot_face, v64[faces.vertex_ids][:, k], minlength=len(faces))
                           for k in range(3)], axis=1)[surface] / faces.sizes[surface, None]
        material[surface] = source.surface_material(centre, faces.surface_id[surface])
    return MeshData(points=points, point_start=verts.start, counts=faces.sizes.astype(np.int32),
                    face_start=faces.shard_start, slot_start=faces.offsets, indices=verts.face_indices.astype(np.int32),
                    extents=extents, is_cut=is_cut, normals=normals, st=st, uniform_normals=uniform, volume=vol,
                    com=com, inertia_unit=inertia, surface_material=material)


def _region_normals(v64, faces, slot_face, slot_normal, face_normal, region_normals):
    """(slot normals (m, 3), per-face plane normals (f, 3), (f,) bool refined cut faces) for faces
    that carry ``region``: at each corner of a refined cut face the area-weighted mean normal of
    the triangles of the same planar face around the vertex, oriented for the corner's shard; the
    box projection of the texture coordinates follows the planar face (no seams across it).
    region_normals: (r, 3) each planar face's normal for its lower shard."""
    from ..geometry.polygons import vector_areas

    rough = faces.region >= 0
    plane_normal = face_normal.copy()
    if not rough.any():
        return slot_normal, plane_normal, rough
    area = vector_areas(v64, faces.offsets, faces.vertex_ids)  # (f, 3)
    region = np.maximum(faces.region, 0)
    side = np.where(np.einsum("ij,ij->i", area, region_normals[region]) >= 0, 1.0, -1.0)  # +1: the lower shard
    plane_normal[rough] = region_normals[region[rough]] * side[rough, None]
    slots = np.flatnonzero(rough[slot_face])
    face = slot_face[slots]
    key = region[face] * (int(faces.vertex_ids.max()) + 1) + faces.vertex_ids[slots]  # (planar face, vertex)
    _, corner = np.unique(key, return_inverse=True)
    corner = corner.reshape(-1)
    total = np.zeros((int(corner.max()) + 1, 3))
    np.add.at(total, corner, area[face] * side[face, None])  # both shards' triangles, one orientation
    mean = total[corner] / np.maximum(np.linalg.norm(total[corner], axis=1, keepdims=True), 1e-300)
    slot_normal = slot_normal.copy()
    slot_normal[slots] = mean * side[face, None]
    return slot_normal, plane_normal, rough


def unstorable_shards(fr: Fracture) -> list:
    """Shards (indices) that storing the points in float32 (welded by ``fr.stored_vertex_map``) would
    leave other than closed 2-manifolds of faces with area (``closed_manifold``); [] when none, as a
    rule. Computed once per fracture (``fracture`` asks it of given sites, ``mesh_data``
    of every fracture it writes)."""
    if "_unstorable" not in fr.__dict__:
        vertex_map = fr.stored_vertex_map
        fr.__dict__["_unstorable"] = [] if vertex_map is None else _broken_by_welding(
            fr.faces.welded(vertex_map), vertex_map, fr.vertices.astype(np.float32))
    return fr.__dict__["_unstorable"]


def _refuse(bad: list) -> None:
    """Raise ``FractureError`` for the shards ``bad`` that float32 would break, if any: features finer
    than float32 resolves at the solid's size, from sites too close to degenerate."""
    from ..errors import FractureError

    if bad:
        raise FractureError(
            f"{len(bad)} shard(s) have features finer than float32 resolves at this size (first: shard {bad[0]}): "
            "the sites are too close to degenerate (nearly a lattice?); move them apart by more than 1e-7 of the "
            "solid's size")


def _broken_by_welding(faces, vertex_map: np.ndarray, v32: np.ndarray) -> list:
    """The shards that ``faces`` welded by ``vertex_map`` (nv,) leave other
    than closed 2-manifolds of faces with area, their points ``v32`` (nv, 3) float32."""
    from ..geometry.polygons import vector_areas

    moved = np.flatnonzero(vertex_map != np.arange(len(vertex_map)))
    slot_face = polygon_of_slot(faces.offsets)
    touched = np.unique(faces.shard[slot_face[np.isin(faces.vertex_ids, vertex_map[moved])]])
    bad = []
    for shard in touched.tolist():
        f0, f1 = faces.shard_start[shard], faces.shard_start[shard + 1]
        offsets = faces.offsets[f0 : f1 + 1] - faces.offsets[f0]
        ids = faces.vertex_ids[faces.offsets[f0] : faces.offsets[f1]]
        area = np.linalg.norm(vector_areas(v32.astype(np.float64), offsets, ids), axis=1)
        if not (np.all(area > 0) and closed_manifold(offsets, ids)):
            bad.append(shard)
    return bad


def closed_manifold(offsets: np.ndarray, ids: np.ndarray) -> bool:
    """Whether polygons (CSR ``offsets`` (f + 1,), ``ids`` (m,)) are a closed 2-manifold: every
    directed edge once and its reverse once, and the corners at each point one cycle (two points
    made one give two fans at it, a pinch that the edges alone do not show)."""
    from ..geometry.polygons import connected_labels, next_in_polygon

    nxt = next_in_polygon(offsets)
    prev = np.empty_like(nxt)
    prev[nxt] = np.arange(len(nxt))
    edges = np.stack([ids, ids[nxt]], axis=1)
    forward, backward = np.unique(edges, axis=0), np.unique(edges[:, ::-1], axis=0)
    if len(forward) != len(edges) or not np.array_equal(forward, backward):
        return False
    # around point v, the corner leaving along v -> q is followed by the corner entering along q -> v
    span = int(ids.max()) + 1
    leaving = ids * span + ids[nxt]
    entering = ids * span + ids[prev]
    by_leaving, by_entering = np.argsort(leaving), np.argsort(entering)
    pairs = np.stack([by_leaving, by_entering], axis=1)  # leaving[by_leaving[k]] == entering[by_entering[k]]
    _, fan = connected_labels(len(ids), pairs)
    return len(np.unique(ids)) == len(np.unique(ids * len(ids) + fan))


def _normals(face_normal, slot_normal, faces, slot_face, uniform, n) -> Primvar:
    """Indexed normals, one per face for all-flat shards, per corner for the others (as one flat
    primvar: each shard's values are its distinct face or corner normals; a shard whose faces all
    differ lists them in face order)."""
    shard_of_slot = faces.shard[slot_face]
    corner_rows = ~uniform[shard_of_slot]
    face_rows = uniform[faces.shard]
    u_vals, u_start, u_local = indexed(face_normal[face_rows].astype(np.float32), faces.shard[face_rows], n)
    s_vals, s_start, s_local = indexed(slot_normal[corner_rows].astype(np.float32), shard_of_slot[corner_rows], n)
    # a shard is either uniform or smooth, so each has values in one of the two lists only
    start = u_start + s_start
    values = np.empty((start[-1], 3), np.float32)
    shard_of_value = np.repeat(np.arange(n), np.diff(start))
    from_uniform = uniform[shard_of_value]
    values[from_uniform], values[~from_uniform] = u_vals.reshape(-1, 3), s_vals.reshape(-1, 3)
    indices = np.full(len(slot_face), -1, np.int32)
    indices[corner_rows] = s_local
    face_indices = np.full(len(faces.shard), -1, np.int32)
    face_indices[face_rows] = u_local
    return Primvar(values, start, indices, face_indices)


def _texture_coordinates(faces, bounds, source, face_normal, slot_face, v64) -> Primvar:
    """Cut faces box-projected (scaled by the solid's ``bounds`` (2, 3)), the source's own
    coordinates on its surface, indexed per shard."""
    lo, hi = bounds
    size = float(np.max(hi - lo))
    axis = np.argmax(np.abs(face_normal), axis=1)[slot_face]
    uv_axes = np.array([[1, 2], [0, 2], [0, 1]])[axis]
    local = (v64[faces.vertex_ids] - lo) / size
    st = np.take_along_axis(local, uv_axes, axis=1)
    surface_slot = ~faces.is_cut[slot_face]
    if source.has_st and surface_slot.any():  # the source's own texture coordinates on its surface
        st[surface_slot] = source.surface_st(v64[faces.vertex_ids[surface_slot]], faces.surface_id[slot_face[surface_slot]])
    values, start, local_index = indexed(st.astype(np.float32), faces.shard[slot_face], len(faces.shard_start) - 1)
    return Primvar(values, start, local_index)
