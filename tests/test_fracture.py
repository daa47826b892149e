"""The fracture core: exact tiling, crack-free shared faces, true Voronoi cells, mass properties."""
import numpy as np
import pytest
import trimesh

import usdfracture as uf
from checks import assert_valid_tiling, reference_cell_volume, shard_faces, shared_faces_identical



def test_box_tiles_exactly(each_engine):
    fr = uf.fracture(uf.Box(), n=300, seed=3, engine=each_engine)
    assert fr.delaunay == each_engine
    assert len(fr.shards) == 300
    assert_valid_tiling(fr, 1.0)


def test_same_seed_same_shards_other_seed_other_shards(each_engine):
    a = uf.fracture(uf.Box(), n=40, seed=7, engine=each_engine)
    b = uf.fracture(uf.Box(), n=40, seed=7, engine=each_engine)
    c = uf.fracture(uf.Box(), n=40, seed=8, engine=each_engine)
    assert np.array_equal(a.sites, b.sites) and not np.array_equal(a.sites, c.sites)
    assert all(np.array_equal(x.points, y.points) and np.array_equal(x.face_indices, y.face_indices)
               for x, y in zip(a.shards, b.shards))


def test_cells_match_an_independent_voronoi_reference(each_engine):
    box = uf.Box(size=(2.0, 1.0, 0.5), center=(0.3, -0.2, 1.0))
    fr = uf.fracture(box, n=40, seed=11, engine=each_engine)
    for i in range(len(fr)):
        ref = reference_cell_volume(fr.sites, i, box.normals, box.offsets)
        assert fr.shards[i].volume == pytest.approx(ref, rel=1e-9)


def test_each_point_of_a_shard_is_nearest_its_own_site(each_engine):
    fr = uf.fracture(uf.Box(), n=60, seed=2, engine=each_engine)
    for s in fr.shards:
        d = np.linalg.norm(s.points[:, None, :] - fr.sites[None, :, :], axis=2)
        own = d[:, s.index]
        assert np.all(own <= d.min(axis=1) + 1e-12)


def test_shards_are_convex_and_faces_know_their_neighbours(each_engine):
    fr = uf.fracture(uf.Box(), n=50, seed=5, engine=each_engine)
    for s in fr.shards:
        for f, nb in zip(shard_faces(s), s.face_neighbors):
            p = s.points[f]
            normal = np.cross(p[1] - p[0], p[2] - p[0])
            normal /= np.linalg.norm(normal)
            assert np.all((s.points - p[0]) @ normal <= 1e-12)
            if nb >= 0:  # the face is the bisector plane of the two sites
                mid = 0.5 * (fr.sites[s.index] + fr.sites[nb])
                axis = fr.sites[nb] - fr.sites[s.index]
                assert np.allclose((p - mid) @ axis, 0.0, atol=1e-12)
                assert normal @ axis > 0  # outward: towards the neighbour
            else:  # on the box surface
                assert np.min(np.abs(fr.solid.normals @ normal - 1.0)) < 1e-12
        assert set(s.neighbors.tolist()) == set(s.face_neighbors[s.face_neighbors >= 0].tolist())


def test_mass_properties_match_trimesh(each_engine):
    fr = uf.fracture(uf.Box(size=(1, 2, 3)), n=30, seed=1, density=2500.0, engine=each_engine)
    for s in fr.shards:
        tris = [(f[0], f[i], f[i + 1]) for f in shard_faces(s) for i in range(1, len(f) - 1)]
        mesh = trimesh.Trimesh(s.points, tris, process=False)
        mesh.density = 2500.0
        assert s.volume == pytest.approx(mesh.volume, rel=1e-12)
        assert s.mass == pytest.approx(mesh.mass, rel=1e-12)
        assert np.allclose(s.center_of_mass, mesh.center_mass, atol=1e-13)
        assert np.allclose(s.inertia, mesh.moment_inertia, rtol=1e-9, atol=1e-12 * np.abs(s.inertia).max())
        r, m = s.principal_axes, s.principal_moments
        assert np.allclose(r @ np.diag(m) @ r.T, s.inertia, atol=1e-12 * m.max())
        assert np.linalg.det(r) == pytest.approx(1.0)


def test_oriented_box_and_convex_mesh(each_engine):
    rot = trimesh.transformations.rotation_matrix(0.7, [1, 2, 3])[:3, :3]
    box = uf.Box(size=(1.0, 0.4, 2.0), center=(5, 0, -1), rotation=rot)
    assert_valid_tiling(uf.fracture(box, n=80, seed=0, engine=each_engine), 0.8)
    ico = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    fr = uf.fracture(ico, n=60, seed=0, engine=each_engine)
    assert_valid_tiling(fr, ico.volume, rel=1e-11)


def test_planes_as_input(each_engine):
    normals = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [1, 1, 1]], float)
    offsets = np.array([1, 1, 1, 1, 1, 1, 1.5])
    fr = uf.fracture((normals, offsets), n=40, seed=0, engine=each_engine)
    corner = 1.5**3 / 6  # x + y + z <= 1.5 cuts a corner tetrahedron with legs 1.5 off the cube
    assert_valid_tiling(fr, 8.0 - corner, rel=1e-11)


def test_given_sites_keep_their_order(each_engine):
    sites = np.array([[0.1, 0.1, 0.1], [0.9, 0.2, 0.5], [0.5, 0.8, 0.3]])
    fr = uf.fracture(uf.Box(center=(0.5, 0.5, 0.5)), sites=sites, engine=each_engine)
    assert np.array_equal(fr.sites, sites)
    for i, s in enumerate(fr.shards):
        assert np.array_equal(s.site, sites[i])


def test_shared_face_vertices_are_the_same_numbers(each_engine):
    fr = uf.fracture(uf.Box(), n=100, seed=9, engine=each_engine)
    assert shared_faces_identical(fr)
    # and globally, from the coordinates alone (random sites are in general position): a Voronoi
    # vertex inside the box is the corner of 4 cells, where a Voronoi edge (3 cells) pierces a face
    # of the box of 3, where a Voronoi face (2 cells) meets an edge of the box of 2, a box corner of 1
    count = {}
    for s in fr.shards:
        for p in map(tuple, s.points.tolist()):
            count[p] = count.get(p, 0) + 1
    pts = np.array(list(count))
    on_box = (np.abs(np.abs(pts) - 0.5) == 0).sum(axis=1)  # how many box planes the vertex lies on
    uses = np.array(list(count.values()))
    for planes, cells in ((0, 4), (1, 3), (2, 2), (3, 1)):
        np.testing.assert_array_equal(uses[on_box == planes], cells)
    assert (on_box == 3).sum() == 8 and (on_box == 0).sum() > 100


@pytest.mark.parametrize("subdivisions, n", [(3, 30), (3, 400), (1, 200)])
def test_many_planes_clip_in_stages_and_match_the_reference(subdivisions, n, each_engine):
    """Fine tessellations go through the coarse support polytopes first (over 32 and 400 planes)."""
    ball = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.5)
    solid = uf.convex_from_trimesh(ball)
    fr = uf.fracture(solid, n=n, seed=1, engine=each_engine)
    assert_valid_tiling(fr, ball.volume, rel=1e-11)
    for i in range(0, n, max(1, n // 8)):
        ref = reference_cell_volume(fr.sites, i, solid.normals, solid.offsets)
        assert fr.shards[i].volume == pytest.approx(ref, rel=1e-8)
    # no face is left on a support plane: every surface face lies on one of the solid's planes
    planes = -1 - fr.complex.face_cells[:, 1][fr.complex.face_cells[:, 1] < 0]
    assert planes.max() < len(solid.normals)
