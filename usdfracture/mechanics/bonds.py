"""Bonds (glue): one per pair of shards that share a cut face, with the section properties of that
face and the loads that break it.

A bond is the shared face read as a beam section joining the two shards. From its polygon: area A,
centroid, unit normal n (from the first shard to the second), the principal axes e1, e2 of the face
in its plane, the second moments of area about them (I1, I2), Saint-Venant's torsion constant J, the
section moduli Z1 = I1 / c2, Z2 = I2 / c1 (c the farthest corner from each axis) and the torsion
modulus Zt = T / tau_max (``torsion.torsion_section``, from the face's area and perimeter). With the
material's tensile, compressive and shear strengths st, sc, ss, each load alone breaks the bond at

    tension st A, compression sc A, shear ss A, bending st Z1 / st Z2, torsion ss Zt

(elastic first-crack capacities: the moment that brings the extreme corner of the face to the
tensile strength, the torque that brings the peak torsional shear to the shear strength); loads that
act together are combined into the face's peak stresses (``stress.utilisation``).

Faces far smaller than the typical shared face are slivers: a pair whose shared face is below
``MIN_AREA_FRACTION`` of the median bond area is not bonded on its own, unless that would leave one
of its shards with no bond at all (then its largest face is kept).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry.polygons import cross, dot, next_in_polygon, polygon_of_slot, rows
from ..geometry.shards import Fracture
from .stress import coulomb_friction
from .torsion import torsion_section

MIN_AREA_FRACTION = 0.2  #: shared faces below this fraction of the median bond area are slivers
DEFAULT_TENSILE_PA = 1.0e6  #: tensile strength (Pa) when none is given: a weak concrete (C30/37: 2.9 MPa)
COMPRESSIVE_RATIO = 10.0  #: compressive / tensile strength when only the tensile one is given
SHEAR_RATIO = 1.0  #: shear / tensile strength when only the tensile one is given


@dataclass(frozen=True)
class Strength:
    """The material strengths a bond fails at (Pa): tensile, compressive and shear.

    Defaults from the tensile strength: brittle materials (concrete, stone, glass, ceramics) are
    8-15 times stronger in compression than in tension (concrete C30/37: 30 / 2.9 MPa, EN 1992-1-1
    Table 3.1), hence ``COMPRESSIVE_RATIO`` 10; pure shear loads a brittle material's principal
    stress to the shear stress itself, so it cracks in shear at its tensile strength
    (``SHEAR_RATIO`` 1, the maximum principal stress criterion)."""

    tensile: float = DEFAULT_TENSILE_PA
    compressive: float = DEFAULT_TENSILE_PA * COMPRESSIVE_RATIO
    shear: float = DEFAULT_TENSILE_PA * SHEAR_RATIO

    @classmethod
    def from_options(cls, tensile=None, compressive=None, shear=None) -> "Strength":
        """Strengths in Pa from what the user gave (None: the default, or the ratio to the tensile)."""
        for name, v in (("--strength", tensile), ("--compressive-strength", compressive),
                        ("--shear-strength", shear)):
            if v is not None and (isinstance(v, bool) or not np.isfinite(v) or not 0 < v < 1e15):
                raise InputError(f"{name} must be a positive number of pascals below 1e15, got {v!r}")
        st = DEFAULT_TENSILE_PA if tensile is None else float(tensile)
        return cls(st, st * COMPRESSIVE_RATIO if compressive is None else float(compressive),
                   st * SHEAR_RATIO if shear is None else float(shear))

    def in_stage_units(self, meters_per_unit: float, kilograms_per_unit: float) -> "Strength":
        """The same strengths in stage units of pressure (kilogramsPerUnit / (metersPerUnit s^2))."""
        k = meters_per_unit / kilograms_per_unit
        return Strength(self.tensile * k, self.compressive * k, self.shear * k)


@dataclass(frozen=True)
class Bonds:
    """Bonds between shards (stage units). b bonds.

    pairs: (b, 2) int64 shard indices, ``pairs[:, 0] < pairs[:, 1]``, sorted.
    area: (b,) shared face area; centroid: (b, 3); normal: (b, 3) unit, from the first shard to the
    second; axis: (b, 3) unit, the face's first principal axis e1 (e2 = normal x e1).
    second_moments: (b, 3) I1, I2 (about e1, e2), second moments of area, and J, the torsion
        constant (length^4).
    section_moduli: (b, 3) Z1 = I1 / c2, Z2 = I2 / c1 and the torsion modulus Zt (length^3).
    diagonal_moduli: (b, 2) the bending moduli for a moment halfway between e1 and e2 and halfway
        between e2 and -e1 (length^3: the moment that brings the extreme corner to a unit stress,
        ``diagonal_moduli``), so a moment of any direction is read off four (``stress.utilisation``).
    length: (b,) distance between the two shards' Voronoi sites: the bond read as a beam of that
        length, stiffness E A / length (a rigid-body-spring network on the Voronoi cells is then
        elastically uniform: the site-to-site line is normal to the face).
    slivers: pairs that share a face but were left unbonded (below ``min_area``).
    """

    pairs: np.ndarray
    area: np.ndarray
    centroid: np.ndarray
    normal: np.ndarray
    axis: np.ndarray
    second_moments: np.ndarray
    section_moduli: np.ndarray
    diagonal_moduli: np.ndarray
    length: np.ndarray
    slivers: int
    min_area: float

    def __len__(self) -> int:
        return len(self.pairs)

    def capacities(self, s: Strength) -> np.ndarray:
        """(b, 9) what breaks each bond, in ``stress.CAPACITY_COLUMNS`` order, in the units of ``s``
        times length^2 (forces) and length^3 (moments): tension, compression, shear, bending about e1,
        bending about e2, torsion, the friction coefficient, bending about the two diagonals."""
        z, d = self.section_moduli, self.diagonal_moduli
        return np.stack([s.tensile * self.area, s.compressive * self.area, s.shear * self.area,
                         s.tensile * z[:, 0], s.tensile * z[:, 1], s.shear * z[:, 2],
                         np.full(len(self), coulomb_friction(s.compressive, s.shear)),
                         s.tensile * d[:, 0], s.tensile * d[:, 1]], axis=1)

    def break_limits(self, s: Strength) -> tuple[np.ndarray, np.ndarray]:
        """(breakForce (b,), breakTorque (b,)) for engines that know only a force and a torque
        magnitude (PhysX): the weakest of the force capacities a load of unknown direction may meet
        (tension or shear; compression, 10x stronger, is not told apart) and the weakest moment
        capacity about the face's axes (bending about e1 or e2, torsion). Each is what breaks the
        bond under that load alone; loads acting together break the component model's bond earlier
        (``stress.utilisation``), which such an engine cannot tell (docs/limits.md, PhysX)."""
        cap = self.capacities(s)
        return np.minimum(cap[:, 0], cap[:, 2]), cap[:, 3:6].min(axis=1)


def _pair_triangles(fr: Fracture):
    """The fan triangles of every cut face seen from its lower-numbered shard: (pair keys (p,)
    = lower * n + higher, pair of each triangle (t,), corners a, b, c (t, 3), vector areas (t, 3),
    areas (t,))."""
    faces = fr.faces
    lower = np.flatnonzero(faces.neighbor > faces.shard)
    tris, tri_inc = faces.triangles()
    keep = np.isin(tri_inc, lower)
    tris, tri_inc = tris[keep], tri_inc[keep]
    v = fr.vertices
    a, b, c = rows(v, tris[:, 0]), rows(v, tris[:, 1]), rows(v, tris[:, 2])
    area_vec = 0.5 * cross(b - a, c - a)  # (t, 3), outward for the lower shard
    key = faces.shard[tri_inc] * len(fr) + faces.neighbor[tri_inc]
    pair_key, pair_of_tri = np.unique(key, return_inverse=True)
    return pair_key, pair_of_tri, a, b, c, area_vec, np.linalg.norm(area_vec, axis=1)


def _pair_perimeters(fr: Fracture, pair_key: np.ndarray) -> np.ndarray:
    """(p,) the length of the boundary of each pair's shared section (``pair_key`` (p,) as
    ``_pair_triangles`` gives them): the edges of its lower shard's cut polygons that no other of
    them shares (a section split into several polygons keeps only its outline)."""
    faces = fr.faces
    lower = faces.neighbor > faces.shard
    slot_face = polygon_of_slot(faces.offsets)
    slots = np.flatnonzero(lower[slot_face])
    u, v = faces.vertex_ids[slots], faces.vertex_ids[next_in_polygon(faces.offsets)[slots]]
    pair = np.searchsorted(pair_key, faces.shard[slot_face[slots]] * len(fr) + faces.neighbor[slot_face[slots]])
    edge = np.stack([pair, np.minimum(u, v), np.maximum(u, v)], axis=1)
    _, inverse, count = np.unique(edge, axis=0, return_inverse=True, return_counts=True)
    outline = count[inverse.ravel()] == 1
    length = np.linalg.norm(rows(fr.vertices, u[outline]) - rows(fr.vertices, v[outline]), axis=1)
    return np.bincount(pair[outline], length, minlength=len(pair_key))


def shared_face_areas(fr: Fracture) -> tuple[np.ndarray, np.ndarray]:
    """(pairs (p, 2), shared area (p,)) of every pair of shards that share cut faces."""
    pair_key, pair_of_tri, _, _, _, _, tri_area = _pair_triangles(fr)
    area = np.bincount(pair_of_tri, tri_area, minlength=len(pair_key))
    return np.stack([pair_key // len(fr), pair_key % len(fr)], axis=1), area


def shared_faces(fr: Fracture) -> dict:
    """Section properties of every pair of shards that share cut faces, seen from the lower-numbered
    shard: dict of pairs (p, 2), area (p,), centroid (p, 3), normal (p, 3), axis (p, 3),
    second_moments (p, 3), section_moduli (p, 3), diagonal_moduli (p, 2) (see ``Bonds``). A pair's faces may be several
    polygons (a shard cut from a non-convex mesh): they are integrated as one section."""
    pair_key, pair_of_tri, a, b, c, area_vec, tri_area = _pair_triangles(fr)
    p = len(pair_key)
    if p == 0:  # one shard, or shards that touch nowhere: no sections
        e = np.zeros((0, 3))
        return dict(pairs=np.zeros((0, 2), np.int64), area=np.zeros(0), centroid=e, normal=e, axis=e,
                    second_moments=e, section_moduli=e, diagonal_moduli=np.zeros((0, 2)))

    def sums(w):
        w = w.reshape(len(w), -1)
        return np.stack([np.bincount(pair_of_tri, w[:, k], minlength=p) for k in range(w.shape[1])], axis=1)

    vec = sums(area_vec)
    area = sums(tri_area)[:, 0]
    centroid = sums((a + b + c) / 3.0 * tri_area[:, None]) / area[:, None]
    normal = vec / np.linalg.norm(vec, axis=1)[:, None]
    # second moment of area about the centroid: per triangle (A / 12) (sum p p^T + s s^T)
    o = centroid[pair_of_tri]
    pa, pb, pc = a - o, b - o, c - o
    s = pa + pb + pc
    outer = (pa[:, :, None] * pa[:, None] + pb[:, :, None] * pb[:, None] + pc[:, :, None] * pc[:, None]
             + s[:, :, None] * s[:, None])
    tensor = sums(outer * (tri_area / 12.0)[:, None, None]).reshape(p, 3, 3)
    axis, e2, i1, i2 = _principal_in_plane(tensor, normal)
    # the extreme corners: farthest from each axis
    corners = np.stack([pa, pb, pc], axis=1).reshape(-1, 3)
    owner = np.repeat(pair_of_tri, 3)
    c2 = np.zeros(p)
    c1 = np.zeros(p)
    np.maximum.at(c2, owner, np.abs(dot(corners, e2[owner])))
    np.maximum.at(c1, owner, np.abs(dot(corners, axis[owner])))
    tiny = np.finfo(float).tiny
    torsion, zt = torsion_section(area, _pair_perimeters(fr, pair_key))
    moduli = np.stack([i1 / np.maximum(c2, tiny), i2 / np.maximum(c1, tiny), zt], 1)
    x, y = dot(corners, axis[owner]), dot(corners, e2[owner])
    diagonal = np.stack([diagonal_moduli(x, y, owner, i1, i2, angle) for angle in (0.25 * np.pi, 0.75 * np.pi)], 1)
    return dict(pairs=np.stack([pair_key // len(fr), pair_key % len(fr)], axis=1), area=area, centroid=centroid,
                normal=normal, axis=axis, second_moments=np.stack([i1, i2, torsion], axis=1), section_moduli=moduli,
                diagonal_moduli=diagonal)


def diagonal_moduli(x: np.ndarray, y: np.ndarray, owner: np.ndarray, i1: np.ndarray, i2: np.ndarray,
                    angle: float) -> np.ndarray:
    """(p,) bending moduli of p faces for a unit moment at ``angle`` (rad) from e1 towards e2: a
    moment (cos a, sin a) stresses a point (x, y) of the face (in its principal axes) by
    cos a * y / I1 - sin a * x / I2, and the modulus is one over the largest of that over the
    face's corners. x, y: (c,) corners relative to the centroid; owner: (c,) their face; i1, i2: (p,)."""
    tiny = np.finfo(float).tiny
    stress = np.abs(np.cos(angle) * y / np.maximum(i1[owner], tiny) - np.sin(angle) * x / np.maximum(i2[owner], tiny))
    peak = np.zeros(len(i1))
    np.maximum.at(peak, owner, stress)
    return 1.0 / np.maximum(peak, tiny)


def _principal_in_plane(tensor: np.ndarray, normal: np.ndarray):
    """(e1 (p, 3), e2 (p, 3), I1 (p,), I2 (p,)): the principal axes of each face's second-moment
    tensor (p, 3, 3) in its plane (e2 = normal x e1) and the second moments about them
    (I1 about e1 = the integral of (x . e2)^2)."""
    n = normal
    helper = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    u = cross(n, helper)
    u /= np.linalg.norm(u, axis=1)[:, None]
    w = cross(n, u)
    suu = np.einsum("pi,pij,pj->p", u, tensor, u)
    sww = np.einsum("pi,pij,pj->p", w, tensor, w)
    suw = np.einsum("pi,pij,pj->p", u, tensor, w)
    angle = 0.5 * np.arctan2(2 * suw, suu - sww)  # the direction of largest spread
    e1 = np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * w
    e2 = cross(n, e1)
    spread1 = np.einsum("pi,pij,pj->p", e1, tensor, e1)  # integral of (x . e1)^2
    spread2 = np.einsum("pi,pij,pj->p", e2, tensor, e2)
    return e1, e2, np.maximum(spread2, 0.0), np.maximum(spread1, 0.0)


def find_bonds(fr: Fracture, *, min_area_fraction: float = MIN_AREA_FRACTION) -> Bonds:
    """The bonds of a fracture: shared faces, slivers dropped (see the module notes)."""
    faces = shared_faces(fr)
    pairs, area = faces["pairs"], faces["area"]
    if len(pairs) == 0:
        e = np.zeros((0, 3))
        return Bonds(np.zeros((0, 2), np.int64), np.zeros(0), e, e, e, e, e, np.zeros((0, 2)), np.zeros(0), 0, 0.0)
    min_area = min_area_fraction * float(np.median(area))
    keep = area >= min_area
    # a shard whose faces are all slivers keeps its largest one
    for shard in np.setdiff1d(np.unique(pairs), np.unique(pairs[keep])):
        mine = np.flatnonzero((pairs == shard).any(axis=1))
        keep[mine[np.argmax(area[mine])]] = True
    sites = fr.sites[fr.site_of_shard]
    length = np.linalg.norm(sites[pairs[keep, 1]] - sites[pairs[keep, 0]], axis=1)
    return Bonds(pairs[keep], area[keep], faces["centroid"][keep], faces["normal"][keep], faces["axis"][keep],
                 faces["second_moments"][keep], faces["section_moduli"][keep], faces["diagonal_moduli"][keep], length,
                 int((~keep).sum()), min_area)
