"""What a shard prim carries: one table that both shard writers iterate.

A planar shard is one ``Mesh`` prim (part ``m``); a detailed shard (rough cut faces) is an ``Xform``
body (``b``) holding a render ``Mesh`` (``r``) and its planar cell as a guide collider ``Mesh``
(``c``); a shard with both surface and interior faces has a ``GeomSubset`` (``s``) per material.
``SHARD_PROPERTIES`` lists every property any of them carries, in the order they are written: its
name, USD type, variability, interpolation, the parts that carry it, the condition (on the shard's
``ShardKind``) for it to appear, and the source of its values (``shard_sources``). ``shardcrate``
writes planar shards straight to crate from this table, ``shardspecs`` writes detailed ones through
``Sdf`` from it; adding a property is one row (and, for new data, one source).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from .crate import FLOAT, INT, QUATF, VEC2F, VEC3F
from .meshdata import MeshData

#: the APIs of a planar shard's Mesh (it is its own body, render mesh and collider)
APIS = ("PhysicsRigidBodyAPI", "PhysicsCollisionAPI", "PhysicsMeshCollisionAPI", "PhysicsMassAPI",
        "MaterialBindingAPI")
BODY_APIS = ("PhysicsRigidBodyAPI", "PhysicsMassAPI")  #: a detailed shard's Xform body
COLLIDER_APIS = ("PhysicsCollisionAPI", "PhysicsMeshCollisionAPI", "MaterialBindingAPI")  #: its collider
HULLS_API = "UsdFractureHullsAPI"  #: on a collider that carries its convex decomposition
SUBSETS = ("surface", "interior")  #: a mixed shard's GeomSubsets, one per material


class ShardKind(NamedTuple):
    """What decides which properties a shard has. Ordered so that sorting kinds sorts planar
    shards into the groups the crate writer writes one after the other."""

    hulls: bool  # not convex: it collides as its convex decomposition
    mixed: bool  # surface and interior faces: a GeomSubset per material
    face_varying: bool  # smooth normals, one per face corner
    indexed: bool  # one normal per face, some faces sharing one: indexed
    physics: bool  # a physics material is bound
    body: bool = True  # its own rigid body (False: a leaf of a chunk, whose body APIs a variant adds)


@dataclass(frozen=True)
class Ragged:
    """An array per shard: shard i's is ``flat[starts[i]:starts[i + 1]]``; value_type: its crate
    element type (``crate.VEC3F``, ``VEC2F`` or ``INT``)."""

    flat: np.ndarray
    starts: np.ndarray
    value_type: int


@dataclass(frozen=True)
class PerShard:
    """One value per shard, ``values`` (k, ...): ``crate.FLOAT`` (k,), ``VEC3F`` (k, 3), ``QUATF``
    (k, 4) as (w, x, y, z); ``None``: a relationship target's name per shard (k,) str."""

    values: np.ndarray
    value_type: int | None


def _always(kind: ShardKind) -> bool:
    return True


@dataclass(frozen=True)
class Property:
    """One row of the table. type_name: the USD value type (``rel`` for a relationship); parts: the
    prims that carry it (letters of ``m``, ``b``, ``r``, ``c``, ``s``); source: the name of its
    values in ``shard_sources`` (``{subset}``: the subset's name), or None for a constant token
    ``value`` (a relationship: the fixed target's name); interpolation: a primvar's, by kind."""

    name: str
    type_name: str
    parts: str
    source: str | None = None
    value: str | None = None
    uniform: bool = False
    interpolation: Callable[[ShardKind], str] | None = None
    when: Callable[[ShardKind], bool] = _always


def _is_body(kind: ShardKind) -> bool:
    return kind.body


def _normals_interpolation(kind: ShardKind) -> str:
    return "faceVarying" if kind.face_varying else "uniform"


SHARD_PROPERTIES = (
    Property("points", "point3f[]", "mrc", "points"),
    Property("faceVertexCounts", "int[]", "mrc", "counts"),
    Property("faceVertexIndices", "int[]", "mrc", "indices"),
    Property("extent", "float3[]", "mrc", "extent"),
    Property("subdivisionScheme", "token", "mrc", value="none", uniform=True),
    Property("primvars:normals", "normal3f[]", "mrc", "normals", interpolation=_normals_interpolation),
    Property("primvars:normals:indices", "int[]", "mrc", "normal_face_indices", when=lambda k: k.indexed),
    Property("primvars:normals:indices", "int[]", "mrc", "normal_corner_indices", when=lambda k: k.face_varying),
    Property("primvars:st", "texCoord2f[]", "mr", "st", interpolation=lambda k: "faceVarying"),
    Property("primvars:st:indices", "int[]", "mr", "st_indices"),
    Property("material:binding", "rel", "mr", "binding"),
    Property("subsetFamily:materialBind:familyType", "token", "mr", value="partition", uniform=True,
             when=lambda k: k.mixed),
    Property("purpose", "token", "c", value="guide", uniform=True),
    Property("physics:approximation", "token", "mc", value="convexHull", uniform=True, when=lambda k: not k.hulls),
    Property("physics:approximation", "token", "mc", value="convexDecomposition", uniform=True,
             when=lambda k: k.hulls),
    Property("usdfracture:hulls:points", "point3f[]", "mc", "hull_points", when=lambda k: k.hulls),
    Property("usdfracture:hulls:counts", "int[]", "mc", "hull_counts", when=lambda k: k.hulls),
    Property("material:binding:physics", "rel", "mc", value="physics", when=lambda k: k.physics),
    Property("physics:mass", "float", "mb", "mass", when=_is_body),
    Property("physics:centerOfMass", "point3f", "mb", "com", when=_is_body),
    Property("physics:diagonalInertia", "float3", "mb", "moments", when=_is_body),
    Property("physics:principalAxes", "quatf", "mb", "quats", when=_is_body),
    Property("elementType", "token", "s", value="face", uniform=True),
    Property("familyName", "token", "s", value="materialBind", uniform=True),
    Property("indices", "int[]", "s", "{subset}_faces"),
    Property("material:binding", "rel", "s", value="{subset}"),
)


@dataclass(frozen=True)
class Part:
    """A prim of a shard: its type, its APIs and its children (name, part) by kind."""

    type_name: str
    apis: Callable[[ShardKind], list]
    children: Callable[[ShardKind], list]


def _subsets(kind: ShardKind) -> list:
    return [(name, "s") for name in SUBSETS] if kind.mixed else []


def _mesh_apis(kind: ShardKind) -> list:
    apis = [a for a in APIS if kind.body or a not in BODY_APIS]
    return [*apis, HULLS_API] if kind.hulls else apis


PARTS = {
    "m": Part("Mesh", _mesh_apis, _subsets),
    "b": Part("Xform", lambda k: list(BODY_APIS) if k.body else [], lambda k: [("render", "r"), ("collider", "c")]),
    "r": Part("Mesh", lambda k: ["MaterialBindingAPI"], _subsets),
    "c": Part("Mesh", lambda k: [*COLLIDER_APIS, HULLS_API] if k.hulls else list(COLLIDER_APIS), lambda k: []),
    "s": Part("GeomSubset", lambda k: ["MaterialBindingAPI"], lambda k: []),
}


def properties_of(part: str, kind: ShardKind, subset: str | None = None) -> list:
    """[(property, source name)] that prim ``part`` of a shard of ``kind`` carries, in order
    (``subset``: the GeomSubset's name, for part ``s``)."""
    out = []
    for p in SHARD_PROPERTIES:
        if part in p.parts and p.when(kind):
            source = p.source.format(subset=subset) if p.source else None
            value = p.value.format(subset=subset) if p.value else None
            out.append((p, source, value))
    return out


def shard_kinds(data: MeshData, convex: np.ndarray, physics: bool, body: bool = True) -> list:
    """(k,) ``ShardKind`` of each shard of ``data`` (convex (k,) bool: collides as its hull; body:
    each shard its own rigid body)."""
    face_start = data.face_start
    faces = np.diff(face_start)
    cut = _cut_counts(data)
    mixed = (cut > 0) & (cut < faces)
    indexed = data.uniform_normals & (np.diff(data.normals.value_start) < faces)
    hulls = ~np.asarray(convex, bool)
    return [ShardKind(bool(h), bool(m), bool(v), bool(i), physics, body)
            for h, m, v, i in zip(hulls, mixed, ~data.uniform_normals, indexed)]


def _cut_counts(data: MeshData) -> np.ndarray:
    """(k,) how many of each shard's faces are cut faces."""
    face_start = data.face_start
    if len(face_start) < 2:
        return np.zeros(0, np.int64)
    return np.add.reduceat(data.is_cut.astype(np.int64), face_start[:-1]) if face_start[-1] > 0 else np.zeros(len(face_start) - 1, np.int64)


def shard_sources(data: MeshData, block) -> dict:
    """{source name: ``Ragged`` or ``PerShard``} of the k shards of ``data`` (a ``ShardBlock``'s
    render or collider mesh data) and ``block`` (their mass properties and hulls), in the order the
    crate writer writes them."""
    k = len(data.face_start) - 1
    face_start, slot_start = data.face_start, data.slot_start
    corner_start = slot_start[face_start]
    n, st = data.normals, data.st
    cut = _cut_counts(data)
    faces = np.diff(face_start)
    sources = {
        "points": Ragged(data.points, data.point_start, VEC3F),
        "counts": Ragged(data.counts, face_start, INT),
        "indices": Ragged(data.indices, corner_start, INT),
        "extent": Ragged(data.extents.reshape(-1, 3), 2 * np.arange(k + 1), VEC3F),
        "normals": Ragged(n.values, n.value_start, VEC3F),
        "st": Ragged(st.values, st.value_start, VEC2F),
        "st_indices": Ragged(st.indices, corner_start, INT),
        "mass": PerShard(np.asarray(block.mass), FLOAT),
        "com": PerShard(np.asarray(block.com), VEC3F),
        "moments": PerShard(np.asarray(block.moments), VEC3F),
        "quats": PerShard(np.asarray(block.quats), QUATF),
        "normal_face_indices": Ragged(n.face_indices, face_start, INT),
        "normal_corner_indices": Ragged(n.indices, corner_start, INT),
    }
    # each mixed shard's faces of each material, numbered within the shard
    local = (np.arange(int(face_start[-1])) - np.repeat(face_start[:-1], faces)).astype(np.int32)
    for name, keep in (("surface", ~data.is_cut), ("interior", data.is_cut)):
        starts = np.zeros(k + 1, np.int64)
        np.cumsum(np.add.reduceat(keep.astype(np.int64), face_start[:-1]) if face_start[-1] > 0 else np.zeros(k, np.int64),
                  out=starts[1:])
        sources[f"{name}_faces"] = Ragged(local[keep], starts, INT)
    sources["hull_points"], sources["hull_counts"] = _hull_sources(block.hulls, k)
    sources["binding"] = PerShard(np.where(cut == faces, "interior", "surface"), None)
    return sources


def _hull_sources(hulls: dict, k: int) -> tuple[Ragged, Ragged]:
    """The hulls' points (h, 3) and point counts (c,) of the k shards (none where a shard is convex)."""
    points, counts = [np.zeros((0, 3), np.float32)], [np.zeros(0, np.int32)]
    point_start, count_start = np.zeros(k + 1, np.int64), np.zeros(k + 1, np.int64)
    for i in range(k):
        hull = hulls.get(i)
        if hull is not None:
            points.append(hull[0])
            counts.append(hull[1])
        point_start[i + 1] = point_start[i] + (0 if hull is None else len(hull[0]))
        count_start[i + 1] = count_start[i] + (0 if hull is None else len(hull[1]))
    return (Ragged(np.concatenate(points), point_start, VEC3F), Ragged(np.concatenate(counts), count_start, INT))
