"""Convex sources without Qhull: a closed mesh that lies behind its own face planes is its own hull.

The numpy test (``own_face_planes``) must give the planes Qhull's hull gives, refuse every mesh
that is not the boundary of one convex solid (dents, several bodies, a surface that covers its
hull twice), and a convex source must then build without importing SciPy at all; plus the two
numpy stand-ins for SciPy on that path: connected components and the sentinels' box."""
import importlib.util
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

import usdfracture as uf
from usdfracture.geometry import delaunay, solids
from usdfracture.geometry.polygons import connected_labels
from usdfracture.geometry.trianglemesh import TriangleMesh
from usdfracture.geometry.voronoi import sentinels


def _by_qhull(mesh, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(solids, "OWN_PLANES_WORK", 0)
        return solids.convexity(mesh)


def _plane_rows(solid):
    return np.round(np.c_[solid.normals, solid.offsets], 9)


def _same_planes(a, b):
    rows_a, rows_b = _plane_rows(a), _plane_rows(b)
    return rows_a.shape == rows_b.shape and np.array_equal(rows_a[np.lexsort(rows_a.T)], rows_b[np.lexsort(rows_b.T)])


def _corner_set(solid):
    return {tuple(r) for r in np.round(solid.vertices, 9).tolist()}


def _subdivided_box():
    """A box whose sides are split into many triangles, with vertices inside faces and on edges."""
    return trimesh.creation.box(extents=(1.0, 0.3, 2.0)).subdivide().subdivide()


CONVEX = {
    "box": lambda: trimesh.creation.box(extents=(1.0, 2.0, 3.0)),
    "subdivided box": _subdivided_box,
    "float32 box": lambda: trimesh.Trimesh(trimesh.creation.box(extents=(0.3, 0.7, 1.1)).vertices.astype(np.float32)
                                           .astype(np.float64) + 1000.1, trimesh.creation.box().faces),
    "icosphere": lambda: trimesh.creation.icosphere(subdivisions=2, radius=0.5),
    "cylinder": lambda: trimesh.creation.cylinder(radius=0.2, height=1.5, sections=24),
    "thin plate": lambda: trimesh.creation.box(extents=(1.0, 1.0, 1e-3)),
}


@pytest.mark.parametrize("name", sorted(CONVEX))
def test_own_planes_are_qhulls_planes(name, monkeypatch):
    mesh = CONVEX[name]()
    own, volume, _ = solids.convexity(mesh)
    hull, _, hull_volume = _by_qhull(mesh, monkeypatch)
    assert own is not None and hull is not None
    assert _same_planes(own, hull)
    assert own.volume == pytest.approx(hull_volume, rel=1e-12) and volume == pytest.approx(abs(mesh.volume))
    assert _corner_set(own) == _corner_set(hull)


@pytest.mark.parametrize("kind", ["Sphere", "Capsule", "Cone", "Cylinder", "Cube"])
def test_usd_primitives_are_their_own_hulls(kind, tmp_path, monkeypatch):
    """At the default resolution every USD primitive takes the numpy route (the capsule: 2 306
    vertices, 4 608 triangles, 2 352 planes), with Qhull's planes."""
    from pxr import Usd
    from sources import prim_stage

    from usdfracture.usd.tessellate import tessellate

    stage = Usd.Stage.Open(str(prim_stage(tmp_path / "p.usda", kind)))
    mesh = tessellate(stage.GetPrimAtPath(f"/World/{kind}"), 48, Usd.TimeCode.Default())[0]
    assert len(mesh.vertices) * len(mesh.faces) <= solids.OWN_PLANES_WORK
    size = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    assert solids.own_face_planes(mesh.vertices, mesh.faces, size) is not None
    own, hull = solids.convexity(mesh)[0], _by_qhull(mesh, monkeypatch)[0]
    assert _same_planes(own, hull) and _corner_set(own) == _corner_set(hull)


@settings(max_examples=40, deadline=None)
@given(st.integers(4, 60), st.integers(0, 2**31))
def test_hulls_of_random_points_agree(n, seed):
    """Any convex hull, written as a mesh: both routes give the same solid."""
    points = np.random.default_rng(seed).normal(size=(n, 3)) * np.array([1.0, 0.5, 2.0])
    mesh = trimesh.convex.convex_hull(points)
    own = solids.own_face_planes(np.asarray(mesh.vertices), np.asarray(mesh.faces), float(np.linalg.norm(mesh.extents)))
    assert own is not None
    with pytest.MonkeyPatch.context() as m:
        hull = _by_qhull(mesh, m)[0]
    assert _same_planes(solids.ConvexSolid(*own, hull.vertices, hull.volume), hull)


def _cube(offset=(0.0, 0.0, 0.0)):
    box = trimesh.creation.box()
    return np.asarray(box.vertices) + offset, np.asarray(box.faces)


def _dented_cube(depth):
    """A cube with the centre of its top side pushed in by ``depth`` (a fan of 4 triangles there)."""
    box = trimesh.creation.box()
    v, f = np.asarray(box.vertices), np.asarray(box.faces)
    top = f[(v[f][:, :, 2] > 0.4).all(axis=1)]
    rest = f[~(v[f][:, :, 2] > 0.4).all(axis=1)]
    ring = [i for i in np.argsort(np.arctan2(v[:, 1], v[:, 0])) if v[i, 2] > 0.4]
    centre = len(v)
    fan = [[ring[k], ring[(k + 1) % 4], centre] for k in range(4)]
    assert len(top) == 2
    return TriangleMesh(np.vstack([v, [0.0, 0.0, 0.5 - depth]]), np.vstack([rest, fan]))


def test_meshes_that_are_not_one_convex_body_are_refused():
    v, f = _cube()
    two_apart = TriangleMesh(np.vstack([v, v + (3.0, 0.0, 0.0)]), np.vstack([f, f + len(v)]))
    twice_over = TriangleMesh(np.vstack([v, v]), np.vstack([f, f + len(v)]))  # a duplicated body in a file
    inward = TriangleMesh(v, f[:, ::-1])
    for mesh in (two_apart, twice_over, inward, _dented_cube(0.05)):
        size = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
        assert solids.own_face_planes(mesh.vertices, mesh.faces, size) is None
    # whichever route decides, a duplicated body is not a convex solid of twice the volume
    assert solids.convexity(twice_over)[0] is None and solids.convexity(two_apart)[0] is None
    assert isinstance(solids.convex_from_trimesh(_dented_cube(1e-12)), solids.ConvexSolid)  # within rounding


def test_a_surface_wrapped_twice_round_its_hull_is_refused():
    """One connected, edge-manifold surface that lies on the hull of a square pyramid twice over
    (its base and sides wind twice round, branched at the apex and the base centre) is behind all
    of its own planes, yet no convex solid: it winds twice round the inside."""
    square = np.array([(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)])
    ring = np.array([np.r_[square[k % 4], 0.0] for k in range(8)])
    apex, base_centre = 8, 9
    vertices = np.vstack([ring, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    faces = np.array([[k, (k + 1) % 8, apex] for k in range(8)] + [[(k + 1) % 8, k, base_centre] for k in range(8)])
    mesh = TriangleMesh(vertices, faces)
    assert not solids.edge_report(mesh)
    assert solids.winding_number(vertices[faces], np.array([0.0, 0.0, 0.3])) == pytest.approx(2.0)
    assert solids.own_face_planes(vertices, faces, 2.0) is None
    assert solids.convexity(mesh)[0] is None


def test_winding_number_of_a_closed_surface():
    v, f = _cube()
    tri = v[f]
    assert solids.winding_number(tri, np.zeros(3)) == pytest.approx(1.0)
    assert solids.winding_number(tri, np.array([0.49, -0.3, 0.2])) == pytest.approx(1.0)
    assert solids.winding_number(tri, np.array([2.0, 0.0, 0.0])) == pytest.approx(0.0, abs=1e-12)
    assert solids.winding_number(tri[:, ::-1], np.zeros(3)) == pytest.approx(-1.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 300), st.floats(0.0, 3.0), st.integers(0, 2**31))
def test_connected_labels_match_scipy(n, edges_per_node, seed):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    pairs = np.random.default_rng(seed).integers(0, n, (int(edges_per_node * n), 2))
    count, labels = connected_labels(n, pairs)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    expected_count, expected = connected_components(graph, directed=False)
    assert count == expected_count and np.array_equal(labels, expected)


def test_connected_labels_of_a_long_shuffled_path():
    order = np.random.default_rng(0).permutation(100_000)
    count, labels = connected_labels(100_000, np.stack([order[:-1], order[1:]], axis=1))
    assert count == 1 and not labels.any()


def test_the_sentinel_box_is_a_closed_outward_surface_through_the_sentinels():
    """TetGen is handed this surface in place of SciPy's hull (test_delaunay checks its tetrahedra
    against Qhull's); it must close round the sentinels, outward, or TetGen would refuse it."""
    points = sentinels(uf.Box(size=(1.0, 2.0, 0.5), center=(3.0, 0.0, 0.0)))
    faces = delaunay.SENTINEL_BOX_TRIANGLES.astype(np.int64)
    directed = {(int(a), int(b)) for t in faces for a, b in zip(t, np.roll(t, -1))}
    assert len(directed) == 36 and all((b, a) in directed for a, b in directed)
    assert set(np.unique(faces)) == set(range(8))
    assert solids.winding_number(points[faces], points.mean(axis=0)) == pytest.approx(1.0)


@pytest.mark.skipif(importlib.util.find_spec("tetgen") is None, reason="tetgen not installed")
def test_a_convex_source_builds_without_scipy(tmp_path):
    """SciPy's import costs more than a 1 000-shard build's work: a cube source with TetGen never
    imports it (Qhull, the engine without TetGen, is SciPy's)."""
    from sources import cube_stage

    source = cube_stage(tmp_path / "cube.usda")
    script = (
        "import sys\n"
        "from usdfracture.build import build\n"
        f"build({str(source)!r}, n=200, seed=0, out={str(tmp_path / 'out.usdc')!r}, engine='tetgen')\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 200), st.integers(0, 2**31), st.sampled_from([1e-5, 1e-2, 0.5]))
def test_close_pairs_are_every_pair_within_the_radius(n, seed, radius):
    """Against comparing every pair, on keys in clusters (as a mesh's facets on one plane are) and
    on a symmetric set where many keys agree in some coordinates."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(max(1, n // 5), 4))
    key = centres[rng.integers(0, len(centres), n)] + rng.normal(scale=radius / 3, size=(n, 4))
    key[: n // 3, :2] = 0.0
    i, j = np.triu_indices(n, k=1)
    expected = {(a, b) for a, b in zip(i.tolist(), j.tolist()) if np.linalg.norm(key[a] - key[b]) <= radius}
    found = {tuple(sorted(p)) for p in solids.close_pairs(key, radius).tolist()}
    assert found == expected
