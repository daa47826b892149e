"""Site distributions for Voronoi fracture, deterministic for a seed.

Every function returns an (n, 3) float64 array of points inside the solid, drawn with
``numpy.random.default_rng(seed)``; the same arguments give the same points on every machine.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from .solids import ConvexSolid

METHODS = ("uniform", "clustered", "impact")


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


def generate(solid: ConvexSolid, n: int, method: str = "uniform", seed: int = 0, **options) -> np.ndarray:
    """Sites by method name: ``uniform``, ``clustered`` or ``impact`` (options go to the method)."""
    if method not in METHODS:
        raise InputError(f"unknown site method {method!r}; choose one of {', '.join(METHODS)}")
    return {"uniform": uniform, "clustered": clustered, "impact": impact}[method](solid, n, seed, **options)
