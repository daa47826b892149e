"""T-junctions: a vertex lying on an edge that a face passes straight over. Each shard must be a
closed 2-manifold, every directed edge once and its reverse once; where a cut face of one shard
and the source surface of another were built from different corner lists (a vertex of the
source's surface lying on the edge of a cut face), refining the cut face from one side's corners
leaves the other side's vertex on an edge it no longer has: three directed edges used once
(a -> b in one face, b -> x -> a in the others). ``split_t_junctions`` inserts such vertices into
every face along that edge, on every shard, so both shards of a face keep sharing it.
"""
from __future__ import annotations

import numpy as np

from .polygons import next_in_polygon, offsets_of, polygon_of_slot
from .shards import ShardFaces

MAX_ROUNDS = 4  #: a split can expose another T-junction along the same line: a few rounds at most


def split_t_junctions(faces: ShardFaces, vertices: np.ndarray, tol: float) -> ShardFaces:
    """``faces`` with every T-junction vertex inserted into the faces along its edge.

    vertices: (nv, 3) the shared points; tol: how far (stage units) a vertex may lie off the edge
    it is inserted into (the rest are real holes, left for the checks to report)."""
    for _ in range(MAX_ROUNDS):
        splits = _edge_splits(faces, vertices, tol)
        if not splits:
            return faces
        faces = _insert(faces, splits)
    return faces


def _unmatched(faces: ShardFaces) -> np.ndarray:
    """(k, 3) (shard, from, to) of each directed edge whose reverse its shard does not have."""
    slot_face = polygon_of_slot(faces.offsets)
    u = faces.vertex_ids
    w = u[next_in_polygon(faces.offsets)]
    shard = faces.shard[slot_face]
    nv = int(max(u.max(initial=0), 0)) + 1
    key = (shard * nv + u) * nv + w
    reverse = (shard * nv + w) * nv + u
    return np.stack([shard, u, w], axis=1)[~np.isin(key, reverse)]


def _edge_splits(faces: ShardFaces, vertices: np.ndarray, tol: float) -> dict:
    """{(a, b): [x1, x2, ...]}: the vertices on edge a -> b (in that order from a), for each
    unmatched edge a -> b whose shard has the unmatched path b -> ... -> a back along it."""
    open_edges = _unmatched(faces)
    splits = {}
    for shard in np.unique(open_edges[:, 0]).tolist():
        mine = open_edges[open_edges[:, 0] == shard, 1:].tolist()
        after = {}
        for u, w in mine:
            after.setdefault(u, []).append(w)
        for a, b in mine:
            path, x = [], b
            while len(path) <= len(mine):
                nxt = [y for y in after.get(x, []) if (x, y) != (a, b)]
                if len(nxt) != 1:
                    break
                if nxt[0] == a:
                    if path and _on_segment(vertices, a, b, path, tol):
                        splits[(a, b)] = path[::-1]
                    break
                path.append(nxt[0])
                x = nxt[0]
    return splits


def _on_segment(vertices: np.ndarray, a: int, b: int, inner: list, tol: float) -> bool:
    """Whether the points ``inner`` lie on segment a-b within ``tol``."""
    p, q = vertices[a], vertices[b]
    d = q - p
    length2 = float(d @ d)
    if length2 == 0.0:
        return False
    x = vertices[inner] - p
    t = x @ d / length2
    off = np.linalg.norm(x - t[:, None] * d, axis=1)
    return bool(np.all((t > 0) & (t < 1) & (off <= tol)))


def _insert(faces: ShardFaces, splits: dict) -> ShardFaces:
    """The faces with ``splits`` {(a, b): inner vertices from a to b} inserted after each corner a
    whose next corner is b, and reversed where the face runs b -> a."""
    both = dict(splits)
    both.update({(b, a): inner[::-1] for (a, b), inner in splits.items() if (b, a) not in splits})
    nxt = next_in_polygon(faces.offsets)
    u, w = faces.vertex_ids, faces.vertex_ids[nxt]
    sizes = np.diff(faces.offsets).copy()
    slot_face = polygon_of_slot(faces.offsets)
    keys = set(both)
    hit = np.flatnonzero([(a, b) in keys for a, b in zip(u.tolist(), w.tolist())]) if keys else np.zeros(0, int)
    if not len(hit):
        return faces
    extra = {int(s): both[(int(u[s]), int(w[s]))] for s in hit.tolist()}
    out = []
    start = 0
    for s in sorted(extra):
        out.append(faces.vertex_ids[start:s + 1])
        out.append(np.asarray(extra[s], np.int64))
        sizes[slot_face[s]] += len(extra[s])
        start = s + 1
    out.append(faces.vertex_ids[start:])
    return ShardFaces(shard=faces.shard, neighbor=faces.neighbor, surface_id=faces.surface_id,
                      offsets=offsets_of(sizes), vertex_ids=np.concatenate(out), shard_start=faces.shard_start,
                      complex_face=faces.complex_face, region=faces.region)
