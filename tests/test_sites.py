"""Site distributions: inside the solid, deterministic for a seed, shaped as their names say."""
import numpy as np
import pytest
import trimesh

import usdfracture as uf
from usdfracture.geometry import sites


@pytest.fixture(scope="module")
def ball():
    return uf.convex_from_trimesh(trimesh.creation.icosphere(subdivisions=2, radius=1.0))


@pytest.mark.parametrize("method", sites.METHODS)
def test_inside_the_solid_and_deterministic(ball, method):
    a = sites.generate(ball, 500, method, seed=3)
    b = sites.generate(ball, 500, method, seed=3)
    c = sites.generate(ball, 500, method, seed=4)
    assert a.shape == (500, 3) and np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.all(ball.contains(a, tol=1e-12))


def test_uniform_fills_the_solid_not_its_box(ball):
    pts = sites.uniform(ball, 20000, seed=0)
    # a ball fills pi/6 of its bounding cube: no point in the corners, and the radial law r^3 holds
    r = np.linalg.norm(pts, axis=1)
    assert r.max() <= 1.0
    for q in (0.25, 0.5, 0.75):
        assert np.mean(r <= q) == pytest.approx(q**3, abs=0.02)


def test_clustered_sites_bunch_up(ball):
    from scipy.spatial import cKDTree

    uniform = sites.uniform(ball, 2000, seed=1)
    clustered = sites.clustered(ball, 2000, seed=1)
    d_u = cKDTree(uniform).query(uniform, k=2)[0][:, 1]
    d_c = cKDTree(clustered).query(clustered, k=2)[0][:, 1]
    assert np.median(d_c) < 0.6 * np.median(d_u)


def test_impact_sites_are_dense_near_the_point_and_give_small_pieces_there():
    box = uf.Box(center=(0.5, 0.5, 0.5))
    point = np.array([1.0, 0.5, 0.5])
    fr = uf.fracture(box, 300, method="impact", impact=point, seed=2)
    dist = np.linalg.norm(fr.sites - point, axis=1)
    near, far = dist < 0.25, dist > 0.6
    assert near.sum() > 3 * far.sum() * (0.25**3 / 2) / (1 - 0.6**3)  # denser than uniform by far
    assert np.median(fr.volumes[near]) < 0.2 * np.median(fr.volumes[far])


def test_bad_method_and_counts():
    with pytest.raises(uf.InputError, match="unknown site method"):
        uf.fracture(uf.Box(), 5, method="spiral")
    with pytest.raises(uf.InputError, match="only applies"):
        uf.fracture(uf.Box(), 5, impact=(0, 0, 0))
    with pytest.raises(uf.InputError, match="one or the other"):
        uf.fracture(uf.Box(center=(0.5, 0.5, 0.5)), 3, sites=np.random.default_rng(0).random((4, 3)))
