"""The result of a fracture: shards with shared geometry and exact mass properties.

Every kind of fracture is a ``Fracture``: one shared vertex array and the ``ShardFaces`` table, the
public contract between the modules that make shards (``voronoi``, ``clip``, ``merge``) and the ones
that use them (``bonds``, ``author``, ``mass``). A ``ConvexFracture`` (convex solid) derives its
table from one shared cell complex (``voronoi.CellComplex``); a ``ClippedFracture`` (any closed mesh,
see ``clip``) and a ``MergedFracture`` (``merge``) are given theirs. Per-shard arrays are built for
all shards at once, on first use; ``fracture.shards[i]`` is a light view.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .mass import polyhedra_mass_properties, principal_axes
from .polygons import fan_triangles, next_in_polygon, offsets_of, polygon_of_slot
from .solids import ConvexSolid
from .voronoi import CellComplex, cell_volumes

SOURCE_SURFACE = -1  #: ``ShardFaces.neighbor`` of a face on the solid's own surface


@dataclass(frozen=True)
class ShardFaces:
    """Every face once per shard it bounds (a face *incidence*), wound outward for that shard, the
    incidences sorted by shard. m incidences, n shards.

    shard: (m,) int64 the shard each incidence bounds (non-decreasing).
    neighbor: (m,) int64 the shard across it, ``SOURCE_SURFACE`` on the source's own surface.
    surface_id: (m,) int64 where on the source's surface it lies (a plane of a ``ConvexSolid``, a
        triangle of a ``MeshSolid``), -1 on cut faces.
    offsets: (m + 1,) int64 CSR offsets into ``vertex_ids``.
    vertex_ids: (offsets[-1],) int64 indices into the fracture's shared ``vertices``, wound
        counter-clockwise seen from outside the shard.
    shard_start: (n + 1,) int64 first incidence of each shard.
    complex_face: (m,) int64 the ``CellComplex`` face of each incidence (``ConvexFracture`` only,
        else None).
    region: (m,) int64 the planar cut face each refined cut triangle lies on (``detail``'s
        ``DetailedFracture`` only: -1 on its surface faces; else None).
    """

    shard: np.ndarray
    neighbor: np.ndarray
    surface_id: np.ndarray
    offsets: np.ndarray
    vertex_ids: np.ndarray
    shard_start: np.ndarray
    complex_face: np.ndarray | None = None
    region: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.shard)

    @property
    def sizes(self) -> np.ndarray:
        """(m,) corners of each face."""
        return np.diff(self.offsets)

    @property
    def is_cut(self) -> np.ndarray:
        """(m,) bool: the face is a cut between two shards (not the source's surface)."""
        return self.neighbor >= 0

    def triangles(self) -> tuple[np.ndarray, np.ndarray]:
        """Fan triangles of every face: (triangles (t, 3) into the shared vertices, incidence (t,))."""
        return fan_triangles(self.offsets, self.vertex_ids)

    def block(self, a: int, b: int) -> "ShardFaces":
        """The incidences of shards a .. b - 1 alone, those shards numbered from 0 (``neighbor``
        keeps the fracture's numbering)."""
        f0, f1 = self.shard_start[a], self.shard_start[b]
        s0, s1 = self.offsets[f0], self.offsets[f1]
        return ShardFaces(shard=self.shard[f0:f1] - a, neighbor=self.neighbor[f0:f1], surface_id=self.surface_id[f0:f1],
                          offsets=self.offsets[f0 : f1 + 1] - s0, vertex_ids=self.vertex_ids[s0:s1],
                          shard_start=self.shard_start[a : b + 1] - f0,
                          complex_face=None if self.complex_face is None else self.complex_face[f0:f1],
                          region=None if self.region is None else self.region[f0:f1])

    def welded(self, vertex_map: np.ndarray) -> "ShardFaces":
        """The faces with every vertex id ``v`` replaced by ``vertex_map[v]``: a corner equal to the
        next one is dropped, and a face left with fewer than three corners (no area) goes."""
        ids = vertex_map[self.vertex_ids]
        keep_slot = ids != ids[next_in_polygon(self.offsets)]
        sizes = np.bincount(polygon_of_slot(self.offsets)[keep_slot], minlength=len(self))
        keep = sizes >= 3
        keep_slot &= np.repeat(keep, self.sizes)
        shard = self.shard[keep]
        return ShardFaces(shard=shard, neighbor=self.neighbor[keep], surface_id=self.surface_id[keep],
                          offsets=offsets_of(sizes[keep]), vertex_ids=ids[keep_slot],
                          shard_start=np.searchsorted(shard, np.arange(len(self.shard_start))),
                          complex_face=None if self.complex_face is None else self.complex_face[keep],
                          region=None if self.region is None else self.region[keep])

    def polygons(self, incidences: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(offsets (k + 1,), vertex ids) of the incidences ``incidences`` (k,) alone, in that order."""
        sizes = self.sizes[incidences]
        offsets = offsets_of(sizes)
        slots = np.repeat(self.offsets[incidences] - offsets[:-1], sizes) + np.arange(int(offsets[-1]))
        return offsets, self.vertex_ids[slots]

    def select(self, keep: np.ndarray, shard: np.ndarray, neighbor: np.ndarray, n_shards: int) -> "ShardFaces":
        """The incidences ``keep`` (k,) (in that order, sorted by the new ``shard`` (k,)), renumbered
        to ``shard`` / ``neighbor`` (k,) for a fracture of ``n_shards``."""
        offsets, vertex_ids = self.polygons(keep)
        return ShardFaces(shard=shard, neighbor=neighbor, surface_id=self.surface_id[keep], offsets=offsets,
                          vertex_ids=vertex_ids,
                          shard_start=np.searchsorted(shard, np.arange(n_shards + 1)),
                          complex_face=None if self.complex_face is None else self.complex_face[keep],
                          region=None if self.region is None else self.region[keep])


@dataclass(frozen=True)
class ShardVertices:
    """Each shard's own numbering of its vertices (what one Mesh prim stores). p shard points in all.

    vertex_ids: (p,) int64 the shared vertex of each shard point, shard after shard, each shard's in
        increasing shared index.
    start: (n + 1,) int64 first point of each shard.
    face_indices: (offsets[-1],) int64 for every slot of ``ShardFaces.vertex_ids``, the index of that
        vertex among its own shard's points (0-based per shard).
    """

    vertex_ids: np.ndarray
    start: np.ndarray
    face_indices: np.ndarray

    def block(self, a: int, b: int, s0: int, s1: int) -> "ShardVertices":
        """The points of shards a .. b - 1 alone, whose face slots are s0 .. s1 - 1."""
        p0 = self.start[a]
        return ShardVertices(vertex_ids=self.vertex_ids[p0 : self.start[b]], start=self.start[a : b + 1] - p0,
                             face_indices=self.face_indices[s0:s1])


def shard_vertices(faces: ShardFaces, n_vertices: int, n_shards: int) -> ShardVertices:
    """The ``ShardVertices`` numbering of a face table over ``n_vertices`` shared vertices."""
    slot_shard = np.repeat(faces.shard, faces.sizes)
    key = slot_shard * n_vertices + faces.vertex_ids
    uniq, local_of_slot = np.unique(key, return_inverse=True)
    point_shard = uniq // n_vertices
    start = np.searchsorted(point_shard, np.arange(n_shards + 1))
    return ShardVertices(vertex_ids=uniq % n_vertices, start=start,
                         face_indices=local_of_slot.reshape(-1) - start[slot_shard])


class Fracture:
    """Shards of a solid: ``fracture.shards[i]`` for i < ``len(fracture)``.

    Subclasses provide ``vertices`` (nv, 3) float64 shared by all shards, ``site_of_shard`` (n,)
    int64 (the Voronoi site each shard belongs to: several shards share one where a cell cut a
    non-convex solid into separate pieces) and ``faces`` (``ShardFaces``).
    sites: (s, 3) float64 Voronoi sites; density: mass per unit volume for ``mass`` and ``inertia``;
    seed, method: how the sites were drawn (seed None for given sites); sites_moved: how far (solid
    units) ``fracture`` snapped the farthest site to cut a jittered lattice (0: not at all);
    delaunay: the Delaunay engine the cells came from (``qhull`` or ``tetgen``); grain: the unit
    direction the cells were stretched along (``geometry.grain``), or None.
    """

    solid: object
    sites: np.ndarray
    density: float
    seed: object
    method: str
    sites_moved: float = 0.0
    delaunay: str = ""
    grain: np.ndarray | None = None  # (3,) unit: the direction a grain stretched the cells along, if any
    vertices: np.ndarray
    site_of_shard: np.ndarray
    faces: ShardFaces

    def __len__(self) -> int:
        return len(self.site_of_shard)

    def _sites_of(self, base: "Fracture") -> None:
        """Take the solid, sites, density and how the sites were drawn from ``base`` (a fracture
        made from another one: merged, detailed)."""
        self.solid, self.sites, self.density = base.solid, base.sites, base.density
        self.seed, self.method, self.sites_moved = base.seed, base.method, base.sites_moved
        self.delaunay, self.grain = base.delaunay, base.grain

    @property
    def collider(self) -> "Fracture":
        """The fracture whose shards collide and carry the bonds: this one, or the planar cells of
        a fracture whose render meshes are detailed (``detail.DetailedFracture``)."""
        return self

    @property
    def detailed(self) -> bool:
        """Whether the render meshes differ from the colliders (rough cut faces)."""
        return self.collider is not self

    @property
    def shards(self) -> "ShardList":
        return ShardList(self)

    @property
    def convex(self) -> np.ndarray:
        """(n,) bool: shards that are convex (their collider is their own hull)."""
        return np.ones(len(self), dtype=bool)

    def collision_hulls(self, i: int) -> list:
        """Convex pieces, each (k, 3) points in the shards' frame, that stand for shard ``i`` in
        collision: the shard itself when it is convex."""
        return [self.shards[i].points]

    @cached_property
    def shard_vertices(self) -> ShardVertices:
        """Each shard's own numbering of its vertices."""
        return shard_vertices(self.faces, len(self.vertices), len(self))

    @cached_property
    def stored_vertex_map(self) -> np.ndarray | None:
        """(nv,) the vertex each shared vertex is stored as, or None when all differ: vertices that
        round to the same float32 point (closer than float32 resolves, as at random sites by the
        hundred thousand) are stored as one, so no stored face collapses to a sliver of zero area."""
        from .dedup import indexed

        v32 = self.vertices.astype(np.float32)
        distinct, _, index = indexed(v32, np.zeros(len(v32), np.int64), 1)
        if len(distinct) == len(v32):
            return None
        first = np.full(len(distinct), len(v32))
        np.minimum.at(first, index, np.arange(len(v32)))
        return first[index]

    @cached_property
    def _mass(self):
        return self.mass_properties(self.vertices)

    def mass_properties(self, vertices: np.ndarray):
        """(volume (n,), centre of mass (n, 3), inertia (n, 3, 3) for unit density) of every shard,
        computed with ``vertices`` (nv, 3) in place of the shared vertices (e.g. rounded to float32)."""
        tris, tri_face = self.faces.triangles()
        return polyhedra_mass_properties(vertices, tris, self.faces.shard[tri_face], len(self),
                                         self.sites[self.site_of_shard])

    @property
    def volumes(self) -> np.ndarray:
        """(n,) shard volumes."""
        return self._mass[0]

    @property
    def centers_of_mass(self) -> np.ndarray:
        """(n, 3) shard centres of mass."""
        return self._mass[1]

    @property
    def inertia_tensors(self) -> np.ndarray:
        """(n, 3, 3) inertia tensors about each centre of mass, times ``density``."""
        return self._mass[2] * self.density

    @cached_property
    def _principal(self):
        return principal_axes(self.inertia_tensors)

    @property
    def volume(self) -> float:
        """Total volume of all shards (equals the solid's volume up to rounding)."""
        return float(self.volumes.sum())


class ConvexFracture(Fracture):
    """Voronoi shards of a convex solid: shard ``i`` is the cell of ``sites[i]`` clipped to it,
    every face stored once in ``complex`` and shared by the two shards it separates."""

    def __init__(self, solid: ConvexSolid, sites: np.ndarray, complex_: CellComplex, *, density: float = 1.0,
                 seed: int | None = None, method: str = "given") -> None:
        self.solid = solid
        self.sites = sites
        self.complex = complex_
        self.density = float(density)
        self.seed = seed
        self.method = method
        self.site_of_shard = np.arange(len(sites))

    @property
    def vertices(self) -> np.ndarray:
        return self.complex.vertices

    @cached_property
    def faces(self) -> ShardFaces:
        """Every complex face once per cell it bounds, wound outward for that cell."""
        cx = self.complex
        nf = cx.n_faces
        c0, c1 = cx.face_cells[:, 0], cx.face_cells[:, 1]
        inner = np.flatnonzero(c1 >= 0)
        shard = np.r_[c0, c1[inner]]
        face = np.r_[np.arange(nf), inner]
        reverse = np.r_[np.zeros(nf, bool), np.ones(len(inner), bool)]
        neighbor = np.r_[np.where(c1 >= 0, c1, SOURCE_SURFACE), c0[inner]]
        order = np.argsort(shard * nf + face, kind="stable")
        shard, face, reverse, neighbor = shard[order], face[order], reverse[order], neighbor[order]
        sizes = np.diff(cx.face_offsets)[face]
        offsets = offsets_of(sizes)
        # slots of each incidence, reversed (keeping the first vertex) for the second cell
        inc = polygon_of_slot(offsets)
        local = np.arange(len(inc)) - offsets[inc]
        local = np.where(reverse[inc], (sizes[inc] - local) % sizes[inc], local)
        vertex_ids = cx.face_vertices[cx.face_offsets[face][inc] + local]
        surface_id = np.where(neighbor < 0, -1 - cx.face_cells[face, 1], -1)  # the solid plane
        return ShardFaces(shard=shard, neighbor=neighbor, surface_id=surface_id, offsets=offsets,
                          vertex_ids=vertex_ids, shard_start=np.searchsorted(shard, np.arange(len(self) + 1)),
                          complex_face=face)

    @cached_property
    def volumes(self) -> np.ndarray:
        """(n,) shard volumes (from the cell complex directly, without the full mass integrals)."""
        return cell_volumes(self.complex, self.sites)


class ShardList:
    """Sequence of ``Shard`` views of a ``Fracture``."""

    def __init__(self, fracture: Fracture):
        self._fracture = fracture

    def __len__(self) -> int:
        return len(self._fracture)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [Shard(self._fracture, j) for j in range(*i.indices(len(self)))]
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"shard index {i} out of range for {n} shards")
        return Shard(self._fracture, int(i) % n)

    def __iter__(self):
        return (Shard(self._fracture, i) for i in range(len(self)))


class Shard:
    """One piece: a closed polyhedron with outward-wound polygon faces (convex unless cut from a
    non-convex mesh, see ``convex``).

    points: (k, 3) float64 vertices, in the solid's frame; shared vertices are bit-identical
        between neighbouring shards.
    face_counts: (f,) int vertices per face; face_indices: (sum(face_counts),) int into points.
    face_neighbors: (f,) int shard across each face, or ``SOURCE_SURFACE`` (-1).
    """

    def __init__(self, fracture: Fracture, index: int):
        self._f = fracture
        self.index = index

    def __repr__(self) -> str:
        return f"<Shard {self.index}: {len(self.face_counts)} faces, volume {self.volume:.6g}>"

    @property
    def _faces(self) -> slice:
        s = self._f.faces.shard_start
        return slice(s[self.index], s[self.index + 1])

    @property
    def global_vertex_ids(self) -> np.ndarray:
        """(k,) indices of ``points`` in the fracture's shared vertex array."""
        sv = self._f.shard_vertices
        return sv.vertex_ids[sv.start[self.index] : sv.start[self.index + 1]]

    @property
    def points(self) -> np.ndarray:
        return self._f.vertices[self.global_vertex_ids]

    @property
    def face_counts(self) -> np.ndarray:
        return np.diff(self._f.faces.offsets[self._faces.start : self._faces.stop + 1])

    @property
    def face_indices(self) -> np.ndarray:
        off = self._f.faces.offsets
        return self._f.shard_vertices.face_indices[off[self._faces.start] : off[self._faces.stop]]

    @property
    def face_neighbors(self) -> np.ndarray:
        return self._f.faces.neighbor[self._faces]

    @property
    def neighbors(self) -> np.ndarray:
        """Sorted indices of the shards that share a face with this one."""
        nb = self.face_neighbors
        return np.unique(nb[nb >= 0])

    @property
    def site_index(self) -> int:
        """The Voronoi site this shard belongs to (several shards share one where the cell cut the
        solid into separate pieces)."""
        return int(self._f.site_of_shard[self.index])

    @property
    def site(self) -> np.ndarray:
        """(3,) the coordinates of that site."""
        return self._f.sites[self.site_index]

    @property
    def convex(self) -> bool:
        return bool(self._f.convex[self.index])

    @property
    def collision_hulls(self) -> list:
        """Convex pieces (each (k, 3) points) standing for this shard in collision."""
        return self._f.collision_hulls(self.index)

    @property
    def volume(self) -> float:
        return float(self._f.volumes[self.index])

    @property
    def mass(self) -> float:
        return self.volume * self._f.density

    @property
    def center_of_mass(self) -> np.ndarray:
        return self._f.centers_of_mass[self.index]

    @property
    def inertia(self) -> np.ndarray:
        """(3, 3) inertia tensor about the centre of mass, times the fracture's density."""
        return self._f.inertia_tensors[self.index]

    @property
    def principal_moments(self) -> np.ndarray:
        """(3,) principal moments of inertia, ascending."""
        return self._f._principal[0][self.index]

    @property
    def principal_axes(self) -> np.ndarray:
        """(3, 3) rotation whose columns are the principal axes (inertia = R diag(moments) R^T)."""
        return self._f._principal[1][self.index]
