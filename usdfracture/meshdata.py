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

from .polygons import polygon_of_slot, unit_normals
from .shards import Fracture


@dataclass(frozen=True)
class Primvar:
    """A primvar of every shard, flat: ``values`` (v, k) float32 with ``value_start`` (n + 1,) per
    shard; ``indices`` (slots,) int32 into each shard's own values (None: not indexed, one value
    per element)."""

    values: np.ndarray
    value_start: np.ndarray
    indices: np.ndarray | None
    interpolation: str


@dataclass(frozen=True)
class MeshData:
    """Every shard's Mesh data. n shards, f faces (incidences), m face-vertex slots.

    points: (p, 3) float32 with ``point_start`` (n + 1,); counts: (f,) int32 with ``face_start``
    (n + 1,); indices: (m,) int32 into each shard's own points, sliced by ``face_start`` through
    ``slot_start`` (f + 1,) offsets; extents: (n, 2, 3) float32; is_cut: (f,) bool; normals, st:
    ``Primvar``; uniform_normals: (n,) bool, which shards store one normal per face; volume (n,),
    com (n, 3), inertia_unit (n, 3, 3): mass properties of the float32 points at unit density.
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


def row_hash(bits: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """(r,) uint64 hash of rows ``bits`` (r, k) uint64 and their ``owner`` (r,) (splitmix-style)."""
    key = owner.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
    with np.errstate(over="ignore"):
        for j in range(bits.shape[1]):
            key = (key ^ bits[:, j]) * np.uint64(0xBF58476D1CE4E5B9)
            key ^= key >> np.uint64(31)
    return key


def indexed(values: np.ndarray, owner: np.ndarray, n: int, hash_rows=row_hash):
    """(distinct values (v, k) grouped by owner, start (n + 1,), index (r,) of each row in its owner's
    values): the rows of ``values`` (r, k) float32 owned by ``owner`` (r,) (sorted), each distinct row
    of an owner once, in the order it first comes.

    Rows are told apart by a 64-bit hash of their bits and owner (``hash_rows``; one integer sort
    instead of a row-wise one, ten times faster); every row is then checked against its group's first
    row, and a hash collision, were there one, falls back to the row-wise sort."""
    values = np.ascontiguousarray(values, dtype=np.float32)
    bits = values.view(np.uint32).astype(np.uint64)
    key = hash_rows(bits, owner)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    if not (np.array_equal(bits[first[inverse]], bits) and np.array_equal(owner[first[inverse]], owner)):
        rows = np.c_[owner.astype(np.int64), values.view(np.int32)]
        _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.reshape(-1)
    order = np.argsort(first)  # groups by first row: by owner (sorted), then first occurrence
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    firsts = first[order]
    start = np.searchsorted(owner[firsts], np.arange(n + 1))
    local = rank[inverse] - start[owner]
    return values[firsts], start, local.astype(np.int32)


def mesh_data(fr: Fracture, source) -> MeshData:
    """The ``MeshData`` of a fracture of ``source`` (a ``source.Source``: its smooth normals and
    texture coordinates)."""
    faces = fr.faces
    sv = fr.shard_vertices
    n = len(fr)
    v64 = fr.vertices
    v32 = v64.astype(np.float32)
    slot_face = polygon_of_slot(faces.offsets)
    face_normal = unit_normals(v64, faces.offsets, faces.vertex_ids)  # outward for its shard
    is_cut = faces.is_cut
    smooth_face = ~is_cut & bool(source.smooth)
    slot_normal = face_normal[slot_face]
    surface_slot = smooth_face[slot_face]
    if surface_slot.any():
        slot_normal[surface_slot] = source.surface_normals(
            v64[faces.vertex_ids[surface_slot]], slot_normal[surface_slot], faces.surface_id[slot_face[surface_slot]])
    uniform = np.bincount(faces.shard, smooth_face, minlength=n) == 0
    normals = _normals(face_normal, slot_normal, faces, slot_face, uniform, n)
    st = _texture_coordinates(fr, source, face_normal, slot_face, v64)
    points = v32[sv.vertex_ids]
    extents = np.stack([np.minimum.reduceat(points, sv.start[:-1]), np.maximum.reduceat(points, sv.start[:-1])], 1) \
        if n else np.zeros((0, 2, 3), np.float32)
    vol, com, inertia = fr.mass_properties(v32.astype(np.float64))
    return MeshData(points=points, point_start=sv.start, counts=faces.sizes.astype(np.int32),
                    face_start=faces.shard_start, slot_start=faces.offsets, indices=sv.face_indices.astype(np.int32),
                    extents=extents, is_cut=is_cut, normals=normals, st=st, uniform_normals=uniform, volume=vol,
                    com=com, inertia_unit=inertia)


def _normals(face_normal, slot_normal, faces, slot_face, uniform, n) -> Primvar:
    """One normal per face for all-flat shards, indexed corner normals for the others (as one
    flat primvar: each shard's values are its faces' or its distinct corner normals)."""
    shard_of_slot = faces.shard[slot_face]
    corner_rows = ~uniform[shard_of_slot]
    face_rows = uniform[faces.shard]
    # values: per uniform shard its face normals in face order; per smooth shard its distinct corners
    u_vals, u_owner = face_normal[face_rows].astype(np.float32), faces.shard[face_rows]
    s_vals, s_start, s_local = indexed(slot_normal[corner_rows].astype(np.float32), shard_of_slot[corner_rows], n)
    s_owner = np.repeat(np.arange(n), np.diff(s_start))
    owner = np.r_[u_owner, s_owner]
    values = np.r_[u_vals.reshape(-1, 3), s_vals.reshape(-1, 3)]
    order = np.argsort(owner, kind="stable")  # uniform shards' faces keep their order
    start = np.searchsorted(owner[order], np.arange(n + 1))
    indices = np.full(len(slot_face), -1, np.int32)
    indices[corner_rows] = s_local
    return Primvar(values[order], start, indices, "mixed")


def _texture_coordinates(fr, source, face_normal, slot_face, v64) -> Primvar:
    faces = fr.faces
    lo, hi = fr.solid.bounds
    size = float(np.max(hi - lo))
    axis = np.argmax(np.abs(face_normal), axis=1)[slot_face]
    uv_axes = np.array([[1, 2], [0, 2], [0, 1]])[axis]
    local = (v64[faces.vertex_ids] - lo) / size
    st = np.take_along_axis(local, uv_axes, axis=1)
    surface_slot = ~faces.is_cut[slot_face]
    if source.has_st and surface_slot.any():  # the source's own texture coordinates on its surface
        st[surface_slot] = source.surface_st(v64[faces.vertex_ids[surface_slot]], faces.surface_id[slot_face[surface_slot]])
    values, start, local_index = indexed(st.astype(np.float32), faces.shard[slot_face], len(fr))
    return Primvar(values, start, local_index, "faceVarying")
