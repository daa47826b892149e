"""Where Voronoi methods fail: each case gives a valid tiling or one clear error."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st, HealthCheck

import usdfracture as uf
from checks import assert_valid_tiling
from usdfracture.geometry import voronoi


UNIT = uf.Box(center=(0.5, 0.5, 0.5))


def grid(k, lo=0.0, hi=1.0):
    t = np.linspace(lo, hi, k)
    return np.stack(np.meshgrid(t, t, t, indexing="ij"), -1).reshape(-1, 3)


def test_regular_grid_including_the_surface(each_engine):
    fr = uf.fracture(UNIT, sites=grid(5), engine=each_engine)  # 125 sites, many on faces, edges and corners
    assert_valid_tiling(fr, 1.0)
    interior = np.all((fr.sites > 0) & (fr.sites < 1), axis=1)
    assert np.allclose(fr.volumes[interior], 0.25**3, rtol=1e-12)


def test_regular_grid_interior_cells_are_cubes(each_engine):
    fr = uf.fracture(UNIT, sites=(grid(6, 0, 5) + 0.5) / 6, engine=each_engine)
    assert_valid_tiling(fr, 1.0)
    assert np.allclose(fr.volumes, 1 / 216, rtol=1e-12)
    assert all(len(s.face_counts) == 6 and np.all(s.face_counts == 4) for s in fr.shards)


def test_cospherical_sites(each_engine):
    rng = np.random.default_rng(0)
    d = rng.normal(size=(60, 3))
    sites = 0.5 + 0.4 * d / np.linalg.norm(d, axis=1)[:, None]
    fr = uf.fracture(UNIT, sites=np.vstack([sites, [[0.5, 0.5, 0.5]]]), engine=each_engine)
    assert_valid_tiling(fr, 1.0)


def test_coplanar_sites(each_engine):
    rng = np.random.default_rng(1)
    sites = np.c_[rng.random((40, 2)), np.full(40, 0.5)]
    assert_valid_tiling(uf.fracture(UNIT, sites=sites, engine=each_engine), 1.0)


def test_collinear_sites(each_engine):
    sites = np.c_[np.linspace(0.05, 0.95, 12), np.full(12, 0.5), np.full(12, 0.5)]
    fr = uf.fracture(UNIT, sites=sites, engine=each_engine)
    assert_valid_tiling(fr, 1.0)


def test_sites_on_faces_edges_and_corners(each_engine):
    corners = grid(2)
    edges = np.array([[0.5, 0, 0], [0, 0.5, 1], [1, 1, 0.5]])
    faces = np.array([[0.5, 0.5, 0], [0.3, 1, 0.7], [1, 0.2, 0.2]])
    fr = uf.fracture(UNIT, sites=np.vstack([corners, edges, faces, [[0.5, 0.5, 0.5]]]), engine=each_engine)
    assert_valid_tiling(fr, 1.0)


@pytest.mark.parametrize("n", [1, 2])
def test_one_and_two_shards(n, each_engine):
    fr = uf.fracture(UNIT, n=n, seed=0, engine=each_engine)
    assert len(fr) == n
    assert_valid_tiling(fr, 1.0)
    if n == 1:
        assert len(fr.shards[0].face_counts) == 6


def test_duplicate_sites_are_a_clear_error(each_engine):
    sites = np.array([[0.2, 0.2, 0.2], [0.6, 0.6, 0.6], [0.2, 0.2, 0.2]])
    with pytest.raises(uf.InputError, match="duplicate"):
        uf.fracture(UNIT, sites=sites, engine=each_engine)


def test_near_duplicate_sites_are_a_clear_error(each_engine):
    sites = np.array([[0.2, 0.2, 0.2], [0.6, 0.6, 0.6], [0.2, 0.2, 0.2 + 1e-12], [0.8, 0.1, 0.3]])
    with pytest.raises(uf.InputError, match="sites 0 and 2"):
        uf.fracture(UNIT, sites=sites, engine=each_engine)


def test_sites_outside_are_a_clear_error(each_engine):
    with pytest.raises(uf.InputError, match="outside the solid"):
        uf.fracture(UNIT, sites=np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]]), engine=each_engine)


@pytest.mark.parametrize("bad", [0, -3, 2.5, "7", True])
def test_bad_counts_are_a_clear_error(bad, each_engine):
    with pytest.raises(uf.InputError, match="number of pieces"):
        uf.fracture(UNIT, n=bad, engine=each_engine)


def test_thin_slab(each_engine):
    slab = uf.Box(size=(1000.0, 1000.0, 1.0))
    assert_valid_tiling(uf.fracture(slab, n=200, seed=4, engine=each_engine), 1e6, rel=1e-11)


@pytest.mark.parametrize("scale", [1e-3, 1e4])
def test_scaled_coordinates(scale, each_engine):
    box = uf.Box(size=(scale, 2 * scale, scale), center=(3 * scale, 0, 0))
    fr = uf.fracture(box, n=100, seed=6, engine=each_engine)
    assert_valid_tiling(fr, 2 * scale**3)
    ref = uf.fracture(uf.Box(size=(1, 2, 1), center=(3, 0, 0)), sites=fr.sites / scale, engine=each_engine)
    assert np.allclose(fr.volumes / scale**3, ref.volumes, rtol=1e-9)


points = st.lists(
    st.tuples(*[st.floats(0.0, 1.0, allow_nan=False, width=64)] * 3), min_size=1, max_size=40
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(points)
def test_random_sites_tile_or_refuse(each_engine, pts):
    sites = np.array(pts, dtype=float)
    try:
        fr = uf.fracture(UNIT, sites=sites, engine=each_engine)
    except uf.InputError as e:  # only duplicates may be refused
        assert "duplicate" in str(e)
        return
    assert_valid_tiling(fr, 1.0, rel=1e-11)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 4), st.integers(0, 2**31 - 1), st.floats(0.0, 1.0))
def test_snapped_lattice_sites_tile(each_engine, k, seed, keep):
    """Sites drawn from a coarse lattice (ties everywhere: co-spherical, co-planar, on the surface)."""
    rng = np.random.default_rng(seed)
    g = grid(k + 1)
    sites = g[rng.random(len(g)) < max(keep, 1.0 / len(g))]
    if len(sites) == 0:
        sites = g[:1]
    assert_valid_tiling(uf.fracture(UNIT, sites=sites, engine=each_engine), 1.0, rel=1e-11)


@pytest.mark.parametrize("k", [8, 10, 7])
@pytest.mark.parametrize("jitter", [1e-12, 1e-9, 1e-7])
def test_a_lattice_jittered_a_hair_is_snapped_and_cut(k, jitter, each_engine):
    """Sites a hair off a lattice make Voronoi faces below rounding, which cannot be cut as they
    are: they are snapped to a fine grid and cut, and the fracture says how far they moved. A
    fracture snaps only sites whose cells failed (``voronoi_cells_snapped``) and cuts the sites it
    can as given (``test_a_lattice_on_or_clearly_off_its_points_is_cut_as_given``): sites_moved > 0
    is the given sites' failure."""
    box = uf.Box(size=(1.0, 0.7, 1.3), center=(0.31, 0.5, 0.5))
    lo, hi = box.bounds
    t = (np.arange(k) + 0.5) / k
    lattice = np.stack(np.meshgrid(*[lo[i] + t * (hi - lo)[i] for i in range(3)], indexing="ij"), -1).reshape(-1, 3)
    sites = lattice + np.random.default_rng(k).uniform(-jitter, jitter, lattice.shape)
    fr = uf.fracture(box, sites=sites, engine=each_engine)
    assert_valid_tiling(fr, box.volume, rel=1e-11)
    step = 2.0 ** np.floor(np.log2(voronoi.SNAP_GRID * box.scale))
    moved = np.linalg.norm(fr.sites - sites, axis=1)
    assert fr.sites_moved == pytest.approx(moved.max())
    assert 0 < fr.sites_moved <= np.sqrt(3) * step / 2
    assert len(fr) == len(sites)


def test_a_jittered_lattice_in_a_mesh_source_is_snapped_and_cut(each_engine):
    """The same inside a non-convex mesh (its cells come from a box round it, then booleans)."""
    import trimesh

    solid = uf.solid_from_trimesh(trimesh.creation.annulus(r_min=0.3, r_max=0.5, height=0.4))
    t = np.linspace(-0.45, 0.45, 10)
    lattice = np.stack(np.meshgrid(t, t, np.linspace(-0.15, 0.15, 4), indexing="ij"), -1).reshape(-1, 3)
    lattice = lattice[solid.contains(lattice)]
    sites = lattice + np.random.default_rng(0).uniform(-1e-8, 1e-8, lattice.shape)
    fr = uf.fracture(solid, sites=sites, engine=each_engine)
    assert len(fr) == len(sites) and 0 < fr.sites_moved < 2e-5
    assert sum(s.volume for s in fr.shards) == pytest.approx(solid.volume, rel=1e-12)


@pytest.mark.parametrize("jitter", [0.0, 1e-15, 1e-5])
def test_a_lattice_on_or_clearly_off_its_points_is_cut_as_given(jitter, each_engine):
    g = grid(8, 1 / 16, 15 / 16)
    sites = g + np.random.default_rng(0).uniform(-jitter, jitter, g.shape)
    fr = uf.fracture(UNIT, sites=sites, engine=each_engine)
    assert_valid_tiling(fr, 1.0, rel=1e-11)
    assert fr.sites_moved == 0.0 and np.array_equal(fr.sites, sites)


def test_sites_snapping_cannot_help_keep_the_first_error(monkeypatch, each_engine):
    """Where the snapped sites fail too, the error is the one the given sites gave."""
    g = grid(8, 1 / 16, 15 / 16)
    sites = g + np.random.default_rng(0).uniform(-1e-9, 1e-9, g.shape)
    monkeypatch.setattr(voronoi, "SNAP_GRID", 1e-300)  # a grid finer than the jitter: no snapping at all
    with pytest.raises(uf.FractureError, match="jittered"):
        uf.fracture(UNIT, sites=sites, engine=each_engine)


def test_degenerate_repairs_leave_closed_cells(each_engine):
    from usdfracture.geometry import voronoi
    from usdfracture.geometry.polygons import offsets_of

    sites = grid(5)
    fr = uf.fracture(UNIT, sites=sites, engine=each_engine)
    assert voronoi.cell_edges_closed(fr.complex, np.arange(len(sites))).all()
    # and the check does see a hole: drop one face of cell 0
    cx = fr.complex
    keep = np.ones(cx.n_faces, bool)
    keep[np.flatnonzero(cx.face_cells[:, 0] == 0)[0]] = False
    sizes = cx.face_sizes()
    holed = voronoi.CellComplex(cx.vertices, offsets_of(sizes[keep]), cx.face_vertices[np.repeat(keep, sizes)],
                                cx.face_cells[keep])
    ok = voronoi.cell_edges_closed(holed, np.array([0, 1]))
    assert not ok[0]


def _float32_defects(path):
    """Shards of a written stage whose float32 points repeat or whose faces have no area."""
    from pxr import Usd, UsdGeom

    bad = []
    stage = Usd.Stage.Open(str(path))
    for prim in stage.Traverse():
        if prim.GetTypeName() != "Mesh" or not prim.GetName().startswith("Shard_"):
            continue
        mesh = UsdGeom.Mesh(prim)
        pts = np.asarray(mesh.GetPointsAttr().Get(), float)
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
        idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
        starts = np.r_[0, np.cumsum(counts)[:-1]]
        nxt = np.arange(len(idx)) + 1
        nxt[starts + counts - 1] = starts  # each corner's next one round its face
        p = pts[idx]
        areas = np.linalg.norm(np.add.reduceat(np.cross(p, p[nxt]), starts, axis=0), axis=1)
        if len(np.unique(pts, axis=0)) < len(pts) or areas.min() == 0.0:
            bad.append(prim.GetName())
    return bad


def test_vertices_one_in_float32_are_stored_once(tmp_path, each_engine):
    """Random sites by the thousand give Voronoi vertices closer than float32 resolves (here two,
    seed 27 of 3000): stored as they are, a face would collapse to zero area. They are stored as
    one point, the collapsed face dropped, every shard still closed."""
    from sources import cube_stage
    from usdcheck import parsed_physics

    fr = uf.fracture(UNIT, n=3000, seed=27, engine=each_engine)
    assert fr.stored_vertex_map is not None  # the case this test stands for
    src = cube_stage(tmp_path / "cube.usda")
    out = tmp_path / "o.usdc"
    uf.build(str(src), 3000, seed=27, out=str(out), glue=False, engine=each_engine)
    assert _float32_defects(out) == []
    assert len(parsed_physics(str(out))[0]) == 3000


def test_a_weld_that_would_break_a_shard_is_refused(each_engine):
    """Should float32 make one point of two that no edge joins, the shard would pinch: the shard is
    named unstorable and writing it is a clear error instead of a broken mesh."""
    from usdfracture.errors import FractureError
    from usdfracture.geometry.polygons import next_in_polygon
    from usdfracture.usd.meshdata import mesh_data, unstorable_shards

    fr = uf.fracture(UNIT, n=8, seed=0, engine=each_engine)
    assert fr.stored_vertex_map is None and unstorable_shards(fr) == []
    fr = uf.fracture(UNIT, n=8, seed=0, engine=each_engine)  # afresh: the verdict is computed once per fracture
    faces = fr.faces.block(0, 1)
    ids = faces.vertex_ids
    first = faces.vertex_ids[faces.offsets[0] : faces.offsets[1]]
    nxt = ids[next_in_polygon(faces.offsets)]
    joined = set(nxt[ids == first[0]].tolist()) | set(ids[nxt == first[0]].tolist())
    far = next(v for v in ids.tolist() if v not in first.tolist() and v not in joined)  # no edge to first[0]
    vertex_map = np.arange(len(fr.vertices))
    vertex_map[far] = first[0]
    fr.__dict__["stored_vertex_map"] = vertex_map  # the cached property, as if float32 had made them one
    assert 0 in unstorable_shards(fr)
    with pytest.raises(FractureError, match="finer than float32"):
        mesh_data(fr, None)


def test_closed_manifold_tells_a_pinch_from_a_closed_surface():
    from usdfracture.usd.meshdata import closed_manifold
    from usdfracture.geometry.polygons import offsets_of

    tet = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
    pinched = tet + [[a + 3 if a else 0 for a in f] for f in tet]  # a second tetrahedron sharing point 0
    for faces, closed in ((tet, True), (pinched, False), (tet[:3], False), (tet + [tet[0]], False)):
        ids = np.array([v for f in faces for v in f])
        assert closed_manifold(offsets_of([len(f) for f in faces]), ids) is closed
