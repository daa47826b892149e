"""``fracture``: Voronoi shards of a convex solid or of any closed mesh."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .errors import FractureError, InputError
from .geometry import sites as site_methods
from .geometry.delaunay import resolve_engine
from .geometry.shards import ConvexFracture, Fracture
from .geometry.solids import MeshSolid, as_solid
from .geometry.voronoi import sites_moved, snap_to_grid, voronoi_cells_snapped

if TYPE_CHECKING:
    import trimesh

    from .geometry.solids import ConvexSolid

    Solid = ConvexSolid | MeshSolid


def fracture(solid: Solid | trimesh.Trimesh, n: int | None = None, *, seed: int = 0, sites: ArrayLike | None = None,
             method: str = "uniform", impact: ArrayLike | None = None,
             density: float = 1.0, engine: str = "auto", grain: ArrayLike | None = None,
             grain_ratio: float = 1.0) -> Fracture:
    """Cut a solid into Voronoi shards.

    solid: ``usdfracture.Box(...)``, a closed ``trimesh.Trimesh`` (convex or not, any genus,
        several bodies), a ``ConvexSolid``, a ``MeshSolid`` or a ``(normals, offsets)`` pair of
        half-spaces ``normals @ x <= offsets``. Convex solids are cut exactly by planes
        (``shards.ConvexFracture``); other meshes by a mesh boolean per cell (``clip.ClippedFracture``), where
        a cell that cuts the mesh into separate pieces gives one shard per piece.
    n: number of shards (sites drawn by ``method`` with ``seed``); omit it when ``sites`` is given.
    sites: (n, 3) points inside or on the solid, one shard each, in the given order.
    method: ``uniform``, ``clustered``, ``impact`` or ``glass`` (rings and rays round ``impact``,
    ``sites.glass``; ``impact`` is the point where it hits).
    density: mass per unit volume for the shards' ``mass`` and ``inertia``.
    grain, grain_ratio: cells about ``grain_ratio`` times longer along the direction ``grain`` (3,)
    (default the solid's own longest principal axis; the result's ``grain``) than across it, a Voronoi fracture in a scaled metric
    (``geometry.grain``: still an exact planar tiling); 1: no grain.
    engine: the Delaunay engine, ``auto`` (TetGen when installed), ``qhull`` or ``tetgen``; the one the
    cells came from is the result's ``delaunay`` (``qhull`` where TetGen's tetrahedra failed).
    Sites a hair off co-spherical (a jittered lattice), whose cells cannot be cut as they are, or
    given sites whose cells cut in float64 have features float32 cannot store (``meshdata.unstorable_shards``),
    are snapped to a fine grid (``voronoi.SNAP_GRID``) and cut again; the result's ``sites`` are the
    sites cut and ``sites_moved`` says how far the farthest moved (0 where none did).
    """
    solid = as_solid(solid)
    engine = resolve_engine(engine)
    if not np.isfinite(density) or density <= 0:
        raise InputError(f"density must be a positive number, got {density!r}")
    if isinstance(grain_ratio, bool) or not np.isfinite(grain_ratio) or not 0.01 <= grain_ratio <= 100:
        raise InputError(f"--grain-ratio must be a number from 0.01 to 100, got {grain_ratio!r}")
    if grain_ratio != 1.0:
        from .geometry.grain import MappedFracture, grain_map, longest_axis, mapped_solid

        direction = longest_axis(solid) if grain is None else np.asarray(grain, np.float64).reshape(3)
        squeeze = grain_map(direction, grain_ratio)
        squeezed = fracture(mapped_solid(solid, squeeze), n, seed=seed,
                            sites=None if sites is None else np.asarray(sites, np.float64) @ squeeze.T,
                            method=method, impact=None if impact is None else np.asarray(impact, np.float64) @ squeeze.T,
                            density=density, engine=engine)
        return MappedFracture(squeezed, np.linalg.inv(squeeze), solid, direction / np.linalg.norm(direction))
    if sites is not None:
        pts = np.asarray(sites, dtype=np.float64)
        if n is not None and n != len(pts):
            raise InputError(f"n={n} but {len(pts)} sites were given; give one or the other")
        method_name = "given"
    else:
        if n is None:
            raise InputError("give the number of shards n, or the sites")
        options = {"point": impact} if method in ("impact", "glass") else {}
        if impact is not None and method not in ("impact", "glass"):
            raise InputError("an impact point only applies to method='impact' or 'glass'")
        pts = site_methods.generate(solid, n, method, seed, **options)
        method_name = method
    seed_used = seed if sites is None else None
    fr = _cut(solid, pts, density, seed_used, method_name, engine)
    if sites is not None and fr.sites_moved == 0.0:  # drawn sites are never a hair off a lattice
        from .usd.meshdata import unstorable_shards

        if unstorable_shards(fr):  # cut in float64, but float32 cannot store it: snapped, it can
            try:
                snapped = _cut(solid, snap_to_grid(pts, solid), density, seed_used, method_name, engine)
            except (FractureError, InputError):  # snapping made it worse: storing says why
                return fr
            if not unstorable_shards(snapped):
                snapped.sites_moved = sites_moved(pts, snapped.sites)
                return snapped
    return fr


def _cut(solid, pts: np.ndarray, density: float, seed, method: str, engine: str) -> Fracture:
    """The fracture of ``solid`` at sites ``pts`` (n, 3), with ``sites_moved`` and ``delaunay`` set."""
    if isinstance(solid, MeshSolid):
        from .geometry.clip import clip_fracture

        return clip_fracture(solid, pts, density=density, seed=seed, method=method, engine=engine)
    cells, cut_sites, used = voronoi_cells_snapped(pts, solid, engine)
    fr = ConvexFracture(solid, cut_sites, cells, density=density, seed=seed, method=method)
    fr.sites_moved = sites_moved(pts, cut_sites)
    fr.delaunay = used
    return fr
