"""Site distributions for Voronoi fracture, deterministic for a seed.

Every function returns an (n, 3) float64 array of points inside the solid, drawn with
``numpy.random.default_rng(seed)``; the same arguments give the same points on every machine.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from .solids import ConvexSolid, shape_moments, surface_triangles

METHODS = ("uniform", "clustered", "impact", "glass")


def _check_count(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise InputError(f"the number of pieces must be an integer, got {n!r}")
    if n < 1:
        raise InputError(f"the number of pieces must be at least 1, got {n}")
    return int(n)


def _rejection(solid: ConvexSolid, n: int, rng, draw) -> np.ndarray:
    """Draw candidates with ``draw(rng, k)`` (k, 3) until ``n`` lie inside the solid."""
    out: list[np.ndarray] = []
    have = 0
    for _ in range(10_000):
        cand = draw(rng, max(64, 2 * (n - have)))
        cand = cand[solid.contains(cand)]
        out.append(cand)
        have += len(cand)
        if have >= n:
            return np.concatenate(out)[:n]
    raise InputError("could not place sites inside the solid (is it degenerate?)")


def uniform(solid: ConvexSolid, n: int, seed: int = 0) -> np.ndarray:
    """n points uniformly distributed inside the solid (not just its bounding box)."""
    n = _check_count(n)
    lo, hi = solid.bounds
    rng = np.random.default_rng(seed)
    return _rejection(solid, n, rng, lambda r, k: r.uniform(lo, hi, size=(k, 3)))


def clustered(solid: ConvexSolid, n: int, seed: int = 0, *, clusters: int | None = None, spread: float = 0.15):
    """n points in Gaussian clusters around random centres: pieces of very different sizes.

    clusters: number of clusters (default about sqrt(n) / 2); spread: standard deviation as a
    fraction of the typical distance between cluster centres, (volume / clusters)^(1/3).
    """
    n = _check_count(n)
    k = clusters if clusters is not None else max(1, int(round(np.sqrt(n) / 2)))
    k = _check_count(k)
    rng = np.random.default_rng(seed)
    lo, hi = solid.bounds
    centres = _rejection(solid, k, rng, lambda r, m: r.uniform(lo, hi, size=(m, 3)))
    sigma = spread * (solid.volume / k) ** (1.0 / 3.0)

    def draw(r, m):
        return centres[r.integers(0, k, size=m)] + r.normal(0.0, sigma, size=(m, 3))

    return _rejection(solid, n, rng, draw)


def impact(solid: ConvexSolid, n: int, seed: int = 0, *, point=None, falloff: float = 2.0, uniform_share=0.15,
           core: float = 0.03):
    """n points dense near an impact ``point`` and sparse far from it: small pieces where it hits.

    The distance from the point is ``R * (core + (1 - core) * u**falloff)`` (u uniform in [0, 1),
    R the solid's size), so the site density falls off about as r^(1 / falloff - 3) outside a core
    of radius ``core * R`` that keeps the smallest pieces from turning into dust (without it 200
    sites gave a 1e10 mass ratio); ``uniform_share`` of the sites are uniform so the far side still
    breaks into (large) pieces. ``point`` defaults to a corner of the bounding box.
    """
    n = _check_count(n)
    rng = np.random.default_rng(seed)
    lo, hi = solid.bounds
    p = np.asarray(hi if point is None else point, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(p)):
        raise InputError("the impact point must be three finite numbers")
    radius = solid.scale
    n_uniform = int(round(uniform_share * n))

    def draw(r, m):
        d = r.normal(size=(m, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        return p + d * (radius * (core + (1.0 - core) * r.random(m) ** falloff))[:, None]

    near = _rejection(solid, n - n_uniform, rng, draw) if n - n_uniform else np.empty((0, 3))
    far = _rejection(solid, n_uniform, rng, lambda r, m: r.uniform(lo, hi, size=(m, 3))) if n_uniform else near[:0]
    return np.concatenate([near, far])


def glass(solid: ConvexSolid, n: int, seed: int = 0, *, point=None, rays: int | None = None, exponent: float = 1.5,
          core: float = 0.03, noise: float = 0.2) -> np.ndarray:
    """n points on rings and rays round an impact in the solid's mid-plane: a pane's radial and
    concentric cracks, the pieces small at the impact and growing outward.

    The plane is the solid's own: through its centroid, normal to its thinnest principal axis
    (``solids.shape_moments``, so a pane at any angle, or any solid, works). ``point`` (default the
    centroid) is moved onto it. ``rays`` sites to a ring (default sqrt(2 n)), alternate rings turned
    half a step; ring k of K at radius R (core + (1 - core) ((k + 1/2) / K)^exponent), R the plane's
    reach from the point, so ``exponent`` > 1 crowds the rings at the impact (Chaos' radial step
    exponent) and ``core`` keeps the first ring from dust. ``noise`` moves each site by up to that
    fraction of its ring's and ray's spacing, and off the plane by up to a fifth of the thickness, or
    of s^2 / thickness where the site spacing s is below it (the cracks cross the pane slightly
    aslant, as glass cracks do, and the sites are not coplanar; every cell still spans the pane).
    K grows until n sites lie inside; the n nearest the point are kept."""
    n = _check_count(n)
    centre, spread, axes = shape_moments(solid)
    normal, u, w = axes[:, 0], axes[:, 2], axes[:, 1]
    thickness = float(np.sqrt(12.0 * max(spread[0], 0.0)))  # a slab's: its volume spreads t^2 / 12 across it
    p = centre if point is None else np.asarray(point, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(p)):
        raise InputError("the impact point must be three finite numbers")
    p = p - float((p - centre) @ normal) * normal
    rel = surface_triangles(solid)[0] - p  # the farthest point of a solid is a corner of its surface
    reach = 1.05 * float(np.sqrt(((rel @ u) ** 2 + (rel @ w) ** 2).max()))
    m = max(3, int(round(np.sqrt(2.0 * n)))) if rays is None else _check_count(rays)
    for k in range(1, 4 * n + 2):
        r = np.random.default_rng([seed, k])
        ring = np.arange(k)
        radius = reach * (core + (1.0 - core) * ((ring + 0.5) / k) ** exponent)
        step = np.diff(np.r_[0.0, radius])
        theta = 2.0 * np.pi * (np.arange(m)[None, :] + 0.5 * (ring[:, None] % 2)) / m
        theta = theta + noise * (2.0 * np.pi / m) * r.uniform(-0.5, 0.5, size=theta.shape)
        at = radius[:, None] + noise * step[:, None] * r.uniform(-0.5, 0.5, size=theta.shape)
        # off the plane by up to a fifth of the thickness, less where the sites are closer than the
        # pane is thick (by the square of their spacing over it): two sites a ring apart but far apart
        # across the pane would stack their cells through it
        spacing = np.minimum(step, 2.0 * np.pi * radius / m)
        amplitude = 0.2 * thickness * np.minimum(1.0, (spacing / max(thickness, 1e-300)) ** 2)
        off = amplitude[:, None] * r.uniform(-1.0, 1.0, size=theta.shape)
        pts = (p + at[..., None] * (np.cos(theta)[..., None] * u + np.sin(theta)[..., None] * w)
               + off[..., None] * normal).reshape(-1, 3)
        inside = pts[solid.contains(pts)]
        if len(inside) >= n:
            return inside[np.argsort(np.linalg.norm(inside - p, axis=1), kind="stable")[:n]]
    raise InputError("could not place the glass pattern's sites inside the solid (is it degenerate?)")


def generate(solid: ConvexSolid, n: int, method: str = "uniform", seed: int = 0, **options) -> np.ndarray:
    """Sites by method name: ``uniform``, ``clustered``, ``impact`` or ``glass`` (options go to the method)."""
    if method not in METHODS:
        raise InputError(f"unknown site method {method!r}; choose one of {', '.join(METHODS)}")
    return {"uniform": uniform, "clustered": clustered, "impact": impact, "glass": glass}[method](solid, n, seed,
                                                                                                 **options)
