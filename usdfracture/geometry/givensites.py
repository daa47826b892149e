"""Sites the user gave, checked before any cutting, with errors in the frame they were given in.

The cutter works in the solid's root frame (``source.RootFrame``), where the parent's scale,
rotation and mirror are taken out; a user gives sites in the frame of the source prim's parent. An
error that printed root-frame coordinates or distances would name points and lengths the user never
wrote, so ``build`` checks given sites here first and reports them as given.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from .solids import ConvexSolid
from .voronoi import MIN_SITE_SEPARATION, SNAP_TOL

#: the closeness check runs a hair above the cutter's own limit (whose size, for a mesh, is that
#: of a box padded around it), so that for given sites this check, in the user's frame, speaks first
_MARGIN = 1.01


def check_given_sites(solid, sites: np.ndarray, given: np.ndarray, frame: str) -> None:
    """Raise ``InputError`` if a site lies outside ``solid`` or two sites are closer than
    ``MIN_SITE_SEPARATION`` of its size (bounding-box diagonal).

    sites: (n, 3) in the solid's frame; given: (n, 3) the same sites as the user gave them, in the
    frame named ``frame`` (a prim path), which every coordinate and distance of the message is in.
    """
    sites = np.asarray(sites, dtype=np.float64).reshape(-1, 3)
    given = np.asarray(given, dtype=np.float64).reshape(-1, 3)
    if isinstance(solid, ConvexSolid):
        outside = np.flatnonzero(solid.signed_distance_bound(sites) > SNAP_TOL * solid.scale)
    else:
        outside = np.flatnonzero(~solid.contains(sites))
    if len(outside):
        i = int(outside[0])
        raise InputError(f"{len(outside)} of {len(sites)} sites lie outside the solid (first: site {i} at "
                         f"{given[i].tolist()} in the frame of {frame}); give sites inside the solid or on its surface")
    _check_separation(sites, given, _MARGIN * MIN_SITE_SEPARATION * solid.scale, frame)


def _check_separation(sites: np.ndarray, given: np.ndarray, tol: float, frame: str) -> None:
    """Raise if two sites (n, 3) are within ``tol`` (solid frame); the distances reported are
    between the ``given`` points (n, 3), and the limit is ``tol`` stretched as the frame stretches
    that pair (exact for a pair along any direction, whatever the frame's scale or shear)."""
    if len(sites) < 2:
        return
    from scipy.spatial import cKDTree

    pairs = cKDTree(sites).query_pairs(tol)
    if not pairs:
        return
    a, b = (int(k) for k in min(pairs))
    in_solid = float(np.linalg.norm(sites[b] - sites[a]))
    if in_solid == 0.0:
        raise InputError(f"sites {a} and {b} are the same point ({given[a].tolist()} in the frame of {frame}); "
                         f"remove duplicate sites ({len(pairs)} such pair(s))")
    apart = float(np.linalg.norm(given[b] - given[a]))
    limit = tol / _MARGIN * apart / in_solid
    raise InputError(f"sites {a} and {b} are {apart:.3g} apart in the frame of {frame}, closer than {limit:.3g} "
                     f"({MIN_SITE_SEPARATION:g} of the solid's size, where they cannot be cut apart): remove "
                     f"duplicate sites or move them apart ({len(pairs)} such pair(s))")
