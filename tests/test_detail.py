"""Cut-face detail (``--noise``): rough faces that stay exact and crack-free, planar colliders."""
from __future__ import annotations

import numpy as np
import pytest
from sources import cube_stage, l_block_mesh, mesh_stage, torus_mesh
from usdcheck import assert_stage_ok, corner_values

import usdfracture as uf
from usdfracture.geometry.detail import Noise, gradient_noise, roughen, typical_size
from usdfracture.geometry.intersect import crossing_triangles
from usdfracture.geometry.polygons import fan_triangles
from usdfracture.geometry.intersect import ray_winding


def shard_triangles(fr, i):
    """(triangles (t, 3) into fr.vertices) of shard i."""
    f = fr.faces
    a, b = f.shard_start[i], f.shard_start[i + 1]
    tris, _ = fan_triangles(f.offsets[a : b + 1] - f.offsets[a], f.vertex_ids[f.offsets[a] : f.offsets[b]])
    return tris


@pytest.fixture(scope="module", params=["convex", "mesh"])
def detailed(request):
    """A rough fracture of a box (convex path) and of an L-shaped block (the mesh-boolean path)."""
    solid = uf.Box((1.0, 0.8, 0.6)) if request.param == "convex" else l_block_mesh()
    planar = uf.fracture(solid, 16, seed=3)
    return planar, roughen(planar, Noise(0.15), seed=3)


def test_cut_faces_are_shared_vertex_for_vertex(detailed):
    """Crack width 0: each cut triangle of a shard is one of its neighbour's, the same vertex
    ids wound the other way (one stored vertex, so bit-identical)."""
    _, fr = detailed
    f = fr.faces
    tris, inc = fan_triangles(f.offsets, f.vertex_ids)
    cut = f.is_cut[inc]
    own = {(int(f.shard[k]), int(f.neighbor[k]), tuple(np.roll(t, -int(np.argmin(t))))) for t, k in
           zip(tris[cut], inc[cut])}
    for shard, neighbor, tri in own:
        mirrored = (tri[0], tri[2], tri[1])
        assert (neighbor, shard, mirrored) in own


def test_volumes_sum_to_the_solid_and_the_surface_does_not_move(detailed):
    planar, fr = detailed
    assert fr.volume == pytest.approx(planar.solid.volume if hasattr(planar.solid, "volume") else planar.volume,
                                      rel=1e-12)
    assert abs(fr.volume - planar.volume) <= 1e-12 * planar.volume
    assert np.all(fr.volumes > 0)
    nv = len(planar.vertices)
    assert np.array_equal(fr.vertices[:nv], planar.vertices)  # the planar fracture's vertices stay put
    surface = ~fr.faces.is_cut
    slots = np.repeat(surface, fr.faces.sizes)
    assert fr.faces.vertex_ids[slots].max() < nv  # the surface is made of them only


def test_every_point_of_the_solid_is_in_exactly_one_detailed_shard(detailed):
    planar, fr = detailed
    rng = np.random.default_rng(0)
    lo, hi = planar.solid.bounds
    points = rng.uniform(lo, hi, size=(3000, 3))
    inside = planar.solid.contains(points)
    count = np.zeros(len(points), int)
    for i in range(len(fr)):
        count += ray_winding(points, fr.vertices, shard_triangles(fr, i))
    assert np.all(count[inside] == 1) and np.all(count[~inside] == 0)


def test_no_shard_crosses_itself_and_the_faces_are_rough(detailed):
    """An independent triangle-triangle test per shard (radius-search candidates, not the grid
    the clamp uses); the cut faces leave their planes by a good part of the amplitude."""
    planar, fr = detailed
    size = typical_size(planar)
    for i in range(len(fr)):
        tris = shard_triangles(fr, i)
        assert len(crossing_triangles(fr.vertices, tris, 1e-9 * size)) == 0, f"shard {i} crosses itself"
    f = fr.faces
    cut_slots = np.repeat(f.is_cut, f.sizes)
    region = np.repeat(f.region, f.sizes)[cut_slots]
    ids = f.vertex_ids[cut_slots]
    anchor = {}  # each region's plane through one of its planar (unmoved) corners
    for r, v in zip(region, ids):
        if v < len(planar.vertices):
            anchor.setdefault(int(r), v)
    n = fr.region_normals[region]
    distance = np.abs(np.einsum("ij,ij->i", fr.vertices[ids] - fr.vertices[[anchor[int(r)] for r in region]], n))
    amplitude = 0.15 * size
    assert 0.3 * amplitude < distance.max() <= amplitude * (1 + 1e-9)


@pytest.mark.parametrize("solid", ["box", "torus"])
def test_thin_shards_get_less_noise_instead_of_crossing(solid):
    """A large amplitude: convex cells are bounded by construction, pieces of cells in a mesh by the
    same bound among their cut faces and a test against the source's surface."""
    if solid == "box":
        planar, noise = uf.fracture(uf.Box(), 40, seed=5), Noise(0.6, frequency=2.0)
    else:
        planar, noise = uf.fracture(torus_mesh(around=32, across=16), 12, seed=5), Noise(1.0, 2.0, resolution=0.3)
    fr = roughen(planar, noise, seed=5)
    assert fr.clamped > 0
    size = typical_size(planar)
    for i in range(len(fr)):
        assert len(crossing_triangles(fr.vertices, shard_triangles(fr, i), 1e-9 * size)) == 0


def test_noise_is_deterministic_and_bounded():
    p = np.random.default_rng(1).uniform(-50, 50, (20000, 3))
    a, b = gradient_noise(p, 7), gradient_noise(p, 7)
    assert np.array_equal(a, b) and not np.array_equal(a, gradient_noise(p, 8))
    assert np.abs(a).max() <= 1.0 and a.std() > 0.1
    lattice = np.round(p)  # zero at the lattice points (a gradient noise)
    assert np.abs(gradient_noise(lattice, 7)).max() < 1e-12


@pytest.mark.parametrize("glue", [True, False])
def test_a_detailed_asset_passes_the_contract_and_verify(tmp_path, glue):
    from usdfracture.bullet.verify import verify

    src = cube_stage(tmp_path / "cube.usda")
    rough = uf.build(str(src), 12, seed=2, noise=0.15, glue=glue, out=str(tmp_path / "rough.usdc"))
    plain = uf.build(str(src), 12, seed=2, glue=glue, out=str(tmp_path / "plain.usdc"))
    assert rough["detail"]["triangles"] > 10 * 12 * 6 and rough["bonds"] == plain["bonds"]
    assert_stage_ok(rough["out"], 12)
    report = verify(rough["out"], seconds=0.5)
    assert report["ok"], [c for c in report["checks"] if not c["ok"]]
    before = verify(plain["out"], seconds=0.5)

    def penetration(r):
        return next(c["value"] for c in r["checks"] if c["name"] == "initial interpenetration m")

    # the same planar colliders: they start touching as without detail (PyBullet's body frames sit at
    # the centres of mass, which the detail moves a little, so its float32 distances differ a little)
    assert penetration(report) == pytest.approx(penetration(before), rel=0.1)
    first = open(rough["out"], "rb").read()
    uf.build(str(src), 12, seed=2, noise=0.15, glue=glue, out=rough["out"])  # the same again
    assert open(rough["out"], "rb").read() == first


def test_the_stage_layout_renders_detail_and_collides_planar(tmp_path):
    from pxr import Usd, UsdGeom, UsdPhysics

    src = cube_stage(tmp_path / "cube.usda")
    summary = uf.build(str(src), 10, seed=4, noise=0.2, out=str(tmp_path / "rough.usdc"))
    stage = Usd.Stage.Open(summary["out"])
    root = stage.GetPrimAtPath(summary["root"])
    bodies = [p for p in root.GetChildren() if p.HasAPI(UsdPhysics.RigidBodyAPI)]
    assert len(bodies) == 10
    for body in bodies:
        assert body.IsA(UsdGeom.Xform) and body.HasAPI(UsdPhysics.MassAPI)
        render, collider = body.GetChild("render"), body.GetChild("collider")
        assert not render.HasAPI(UsdPhysics.CollisionAPI)
        assert collider.HasAPI(UsdPhysics.CollisionAPI) and collider.HasAPI(UsdPhysics.MeshCollisionAPI)
        assert UsdGeom.Imageable(collider).ComputePurpose() == UsdGeom.Tokens.guide
        assert UsdPhysics.MeshCollisionAPI(collider).GetApproximationAttr().Get() == "convexHull"
        mesh = UsdGeom.Mesh(render)
        points = np.asarray(mesh.GetPointsAttr().Get())
        indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
        normals, st = corner_values(render, "primvars:normals"), corner_values(render, "primvars:st")
        # smooth across a rough face: the corners of a new (moved) point share one normal and one st
        new = np.flatnonzero(np.bincount(indices) >= 4)
        for point in new[:50].tolist():
            at = indices == point
            if np.ptp(normals[at], axis=0).max() < 1e-6:
                assert np.ptp(st[at], axis=0).max() < 1e-6
        assert len(points) > len(np.asarray(UsdGeom.Mesh(collider).GetPointsAttr().Get()))
    assert stage.GetPrimAtPath(summary["root"] + "/Bonds")  # glue as before, between the bodies


def test_a_mesh_source_with_min_volume_and_glue(tmp_path):
    src = mesh_stage(tmp_path / "l.usda", l_block_mesh())
    summary = uf.build(str(src), 14, seed=1, noise=0.12, min_volume=0.02, out=str(tmp_path / "l.usdc"))
    assert summary["bonds"] > 0
    assert_stage_ok(summary["out"], summary["shards"], convex=False)
    # info counts the colliders that carry a decomposition, on a detailed shard's collider child too
    from pxr import Usd, UsdPhysics

    from usdfracture.usd.info import stage_info

    stage = Usd.Stage.Open(summary["out"])
    decomposed = sum(1 for p in stage.Traverse() if p.HasAPI(UsdPhysics.CollisionAPI) and p.HasAPI("UsdFractureHullsAPI"))
    assert decomposed > 0 and stage_info(summary["out"])[summary["root"]]["decomposed_shards"] == decomposed


@pytest.mark.parametrize("options, message", [
    (dict(noise_frequency=3.0), "--noise-frequency only applies with --noise"),
    (dict(noise=2.0), "--noise must be a number from 0 to 1"),
    (dict(noise=0.1, noise_octaves=0), "--noise-octaves must be a number from 1 to 8"),
    (dict(noise=0.1, noise_resolution=0.0), "--noise-resolution must be"),
])
def test_bad_noise_options_are_refused_before_any_work(tmp_path, options, message):
    src = cube_stage(tmp_path / "cube.usda")
    with pytest.raises(uf.InputError, match=message):
        uf.build(str(src), 5, out=str(tmp_path / "x.usdc"), **options)
    assert not (tmp_path / "x.usdc").exists()


def test_preview_draws_the_same_picture_of_surface_and_cut_faces(tmp_path):
    import matplotlib.image

    from usdfracture.usd.preview import INTERIOR_RGB, preview

    src = cube_stage(tmp_path / "cube.usda")
    plain = uf.build(str(src), 8, seed=1, out=str(tmp_path / "plain.usdc"))["out"]
    rough = uf.build(str(src), 8, seed=1, noise=0.2, out=str(tmp_path / "rough.usdc"))["out"]
    first = preview([plain, rough], str(tmp_path / "a.png"))
    second = preview([plain, rough], str(tmp_path / "b.png"))
    assert open(first, "rb").read() == open(second, "rb").read()
    pixels = matplotlib.image.imread(first)[:, :, :3]
    hue = pixels / np.maximum(pixels.max(axis=2, keepdims=True), 1e-9)  # colour regardless of shading
    interior = np.all(np.abs(hue - INTERIOR_RGB / INTERIOR_RGB.max()) < 0.05, axis=2)
    grey = (np.ptp(pixels, axis=2) < 0.06) & (pixels.mean(axis=2) < 0.85)
    assert interior.mean() > 0.005 and grey.mean() > 0.02  # cut faces and surface both show
    with pytest.raises(uf.InputError, match="no fracture"):
        preview([str(src)], str(tmp_path / "c.png"))
    with pytest.raises(uf.InputError, match=r"\.png"):
        preview([plain], str(tmp_path / "c.jpg"))


@pytest.mark.parametrize("name, seed", [("l_block", 2), ("l_block", 4), ("holed_block", 0), ("holed_block", 2)])
def test_rough_shards_of_non_convex_sources_are_closed_manifolds(name, seed):
    """Where a vertex of the source's surface lies on the edge of a cut face, the refined cut face
    must still share that vertex: each rough shard of an L-block and of a block with a hole is a
    closed 2-manifold (every edge once each way; manifold3d accepts it). These seeds left three
    edges used once on 1-3 shards each."""
    import manifold3d

    import sources

    planar = uf.fracture(getattr(sources, f"{name}_mesh")(), 25, seed=seed)
    fr = roughen(planar, Noise(0.2), seed=seed)
    for i in range(len(fr)):
        tris = shard_triangles(fr, i)
        edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
        forward = {tuple(e) for e in edges.tolist()}
        assert all((b, a) in forward for a, b in forward), f"shard {i} has edges used once"
        used = np.unique(tris)
        local = np.searchsorted(used, tris)
        mesh = manifold3d.Mesh64(vert_properties=np.array(fr.vertices[used], order="C"),
                                 tri_verts=np.array(local, dtype=np.uint64, order="C"))
        assert manifold3d.Manifold(mesh).status() == manifold3d.Error.NoError, f"shard {i}"
