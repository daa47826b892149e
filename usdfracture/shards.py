"""The result of a fracture: shards with shared geometry and exact mass properties.

Every kind of fracture is a ``ShardSet``: one shared vertex array and, per shard, its faces as
incidences (a face as seen by one shard, wound outward for it), sorted by shard. A ``Fracture``
(convex solid) derives them from one shared cell complex (see ``voronoi.CellComplex``); a
``ClippedFracture`` (any closed mesh, see ``clip``) is given them. Per-shard arrays are built for
all shards at once, on first use; ``fracture.shards[i]`` is a light view.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np

from .mass import fan_triangles, polyhedra_mass_properties, principal_axes
from .solids import ConvexSolid
from .voronoi import CellComplex, cell_volumes

SOURCE_SURFACE = -1  #: ``face_neighbors`` value of a face on the solid's own surface


class ShardSet:
    """Shards of a solid: ``fracture.shards[i]`` for i < ``len(fracture)``.

    Subclasses provide ``vertices`` (nv, 3) float64, ``cell_of_shard`` (n,) int (the site each
    shard belongs to) and ``_incidence``, a dict of arrays over incidences sorted by shard:
    ``cell`` (m,) the shard, ``neighbor`` (m,) the shard across (``SOURCE_SURFACE`` on the
    source's surface), ``surface_id`` (m,) what the source calls that surface (a plane or a
    triangle; -1 on cut faces), ``offsets`` (m + 1,) into ``verts`` (global vertex ids, wound
    outward), and ``shard_start`` (n + 1,).
    sites: (s, 3) float64 Voronoi sites; density: mass per unit volume for ``mass`` and ``inertia``.
    """

    solid: object
    sites: np.ndarray
    density: float
    seed: object
    method: str

    def __len__(self) -> int:
        return len(self.cell_of_shard)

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
    def _local(self):
        """Per shard: its vertices in order of global index, and the face indices into them."""
        inc = self._incidence
        nv = len(self.vertices)
        slot_cell = np.repeat(inc["cell"], np.diff(inc["offsets"]))
        key = slot_cell * nv + inc["verts"]
        uniq, local_of_slot = np.unique(key, return_inverse=True)
        point_cell = uniq // nv
        point_start = np.searchsorted(point_cell, np.arange(len(self) + 1))
        local_of_slot = local_of_slot - point_start[slot_cell]
        return dict(global_vertex=uniq % nv, point_start=point_start, face_indices=local_of_slot)

    @cached_property
    def _mass(self):
        return self.mass_properties(self.vertices)

    def mass_properties(self, vertices: np.ndarray):
        """(volume (n,), centre of mass (n, 3), inertia (n, 3, 3) for unit density) of every shard,
        computed with ``vertices`` (nv, 3) in place of the shared vertices (e.g. rounded to float32)."""
        inc = self._incidence
        tris, tri_inc = fan_triangles(inc["offsets"], inc["verts"])
        return polyhedra_mass_properties(vertices, tris, inc["cell"][tri_inc], len(self),
                                         self.sites[self.cell_of_shard])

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


class Fracture(ShardSet):
    """Voronoi shards of a convex solid: shard ``i`` is the cell of ``sites[i]`` clipped to it,
    every face stored once in ``complex`` and shared by the two shards it separates."""

    def __init__(self, solid: ConvexSolid, sites: np.ndarray, complex_: CellComplex, *, density: float = 1.0,
                 seed=None, method: str = "given"):
        self.solid = solid
        self.sites = sites
        self.complex = complex_
        self.density = float(density)
        self.seed = seed
        self.method = method
        self.cell_of_shard = np.arange(len(sites))

    @property
    def vertices(self) -> np.ndarray:
        return self.complex.vertices

    @cached_property
    def _incidence(self):
        """Every face once per shard it bounds, wound outward for that shard."""
        cx = self.complex
        nf = cx.n_faces
        c0, c1 = cx.face_cells[:, 0], cx.face_cells[:, 1]
        inner = np.flatnonzero(c1 >= 0)
        cell = np.r_[c0, c1[inner]]
        face = np.r_[np.arange(nf), inner]
        reverse = np.r_[np.zeros(nf, bool), np.ones(len(inner), bool)]
        neighbor = np.r_[np.where(c1 >= 0, c1, SOURCE_SURFACE), c0[inner]]
        order = np.argsort(cell * nf + face, kind="stable")
        cell, face, reverse, neighbor = cell[order], face[order], reverse[order], neighbor[order]
        sizes = np.diff(cx.face_offsets)[face]
        offsets = np.r_[0, np.cumsum(sizes)].astype(np.int64)
        # slots of each incidence, reversed (keeping the first vertex) for the second cell
        inc = np.repeat(np.arange(len(face)), sizes)
        local = np.arange(len(inc)) - offsets[inc]
        local = np.where(reverse[inc], (sizes[inc] - local) % sizes[inc], local)
        verts = cx.face_vertices[cx.face_offsets[face][inc] + local]
        shard_start = np.searchsorted(cell, np.arange(len(self) + 1))
        surface_id = np.where(neighbor < 0, -1 - cx.face_cells[face, 1], -1)  # the solid plane
        return dict(cell=cell, face=face, neighbor=neighbor, surface_id=surface_id, offsets=offsets, verts=verts,
                    shard_start=shard_start)

    @cached_property
    def volumes(self) -> np.ndarray:
        """(n,) shard volumes (from the cell complex directly, without the full mass integrals)."""
        return cell_volumes(self.complex, self.sites)


class ShardList:
    """Sequence of ``Shard`` views of a ``ShardSet``."""

    def __init__(self, fracture: ShardSet):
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

    def __init__(self, fracture: ShardSet, index: int):
        self._f = fracture
        self.index = index

    def __repr__(self) -> str:
        return f"<Shard {self.index}: {len(self.face_counts)} faces, volume {self.volume:.6g}>"

    @property
    def _faces(self) -> slice:
        s = self._f._incidence["shard_start"]
        return slice(s[self.index], s[self.index + 1])

    @property
    def points(self) -> np.ndarray:
        loc = self._f._local
        s = loc["point_start"]
        return self._f.vertices[loc["global_vertex"][s[self.index] : s[self.index + 1]]]

    @property
    def global_vertex_ids(self) -> np.ndarray:
        """(k,) indices of ``points`` in the fracture's shared vertex array."""
        loc = self._f._local
        s = loc["point_start"]
        return loc["global_vertex"][s[self.index] : s[self.index + 1]]

    @property
    def face_counts(self) -> np.ndarray:
        off = self._f._incidence["offsets"][self._faces.start : self._faces.stop + 1]
        return np.diff(off)

    @property
    def face_indices(self) -> np.ndarray:
        off = self._f._incidence["offsets"]
        return self._f._local["face_indices"][off[self._faces.start] : off[self._faces.stop]]

    @property
    def face_neighbors(self) -> np.ndarray:
        return self._f._incidence["neighbor"][self._faces]

    @property
    def neighbors(self) -> np.ndarray:
        """Sorted indices of the shards that share a face with this one."""
        nb = self.face_neighbors
        return np.unique(nb[nb >= 0])

    @property
    def cell(self) -> int:
        """The Voronoi site this shard belongs to (several shards share one where the cell cut
        the solid into separate pieces)."""
        return int(self._f.cell_of_shard[self.index])

    @property
    def site(self) -> np.ndarray:
        return self._f.sites[self.cell]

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
