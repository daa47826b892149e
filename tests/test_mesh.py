"""Fracture of closed non-convex meshes: tiling, islands, decomposition colliders, stages, physics."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

import usdfracture as uf
from usdfracture.geometry.collision import hull_quality
from sources import (holed_block_mesh, l_block_mesh, mesh_stage, shipped_scan_path, torus_mesh,
                     two_bodies_mesh)
from checks import closed_outward
from usdcheck import assert_stage_ok, corner_values

MESHES = {"torus": torus_mesh, "l_block": l_block_mesh, "holed": holed_block_mesh, "two_bodies": two_bodies_mesh,
          "bunny": lambda: trimesh.load(shipped_scan_path(), force="mesh")}


@pytest.fixture(scope="module", params=sorted(MESHES))
def fractured(request):
    mesh = MESHES[request.param]()
    return request.param, mesh, uf.fracture(mesh, 30, seed=1)


def _fan(counts, indices):
    """(t, 3) triangles of convex polygons given as USD counts and indices, fanned from each first corner."""
    out, k = [], 0
    for c in counts:
        out += [(indices[k], indices[k + i], indices[k + i + 1]) for i in range(1, c - 1)]
        k += c
    return np.array(out, dtype=np.int64)


def _shard_mesh(shard):
    return trimesh.Trimesh(shard.points, _fan(shard.face_counts, shard.face_indices), process=False)


def test_shard_volumes_sum_to_the_mesh_and_match_trimesh(fractured):
    name, mesh, fr = fractured
    assert isinstance(fr, uf.ClippedFracture)
    assert abs(fr.volume - mesh.volume) <= 1e-9 * mesh.volume
    for s in fr.shards:
        # closed and outward as polygons: a fan of a face with three corners in line on an edge it
        # shares (manifold3d 4.0 triangulates the holed block so) is not watertight as triangles
        assert closed_outward(s), f"{name} shard {s.index} is not a closed manifold"
        m = _shard_mesh(s)
        assert m.volume > 0
        assert abs(m.volume - s.volume) <= 1e-9 * mesh.volume
        assert np.allclose(m.center_mass, s.center_of_mass, atol=1e-9 * fr.solid.scale)
        assert np.allclose(m.moment_inertia, s.inertia, atol=1e-9 * np.abs(s.inertia).max())


def test_points_lie_in_exactly_one_shard_inside_and_none_outside(fractured):
    name, mesh, fr = fractured
    rng = np.random.default_rng(0)
    lo, hi = mesh.bounds
    x = rng.uniform(lo, hi, (300, 3))
    inside = fr.solid.contains(x)
    count = np.zeros(len(x), int)
    for s in fr.shards:
        box_lo, box_hi = s.points.min(0), s.points.max(0)
        near = np.flatnonzero(np.all((x >= box_lo) & (x <= box_hi), axis=1))
        if len(near):
            solid = uf.MeshSolid(s.points, _fan(s.face_counts, s.face_indices), s.volume)
            count[near[solid.contains(x[near])]] += 1
    assert np.all(count[inside] == 1), f"{name}: {np.sum(count[inside] != 1)} inside points not in exactly one shard"
    assert np.all(count[~inside] == 0)


def test_cut_faces_of_neighbours_coincide(fractured):
    """Every cut face names its neighbour; both sides cover the same area with the same
    vertices (shared, not merely close), and neighbourhood is symmetric."""
    name, mesh, fr = fractured
    faces = fr.faces
    v = fr.vertices
    cut = faces.neighbor >= 0
    pair_area = {}
    pair_verts = {}
    for t in np.flatnonzero(cut):
        ring = faces.vertex_ids[faces.offsets[t] : faces.offsets[t + 1]]
        p = v[ring]
        area = 0.5 * np.linalg.norm(np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0))
        key = (int(faces.shard[t]), int(faces.neighbor[t]))
        pair_area[key] = pair_area.get(key, 0.0) + area
        pair_verts.setdefault(key, set()).update(ring.tolist())
    for (a, b), s in pair_area.items():
        assert (b, a) in pair_area, f"{name}: shard {a} cuts against {b} but not back"
        assert abs(s - pair_area[(b, a)]) <= 1e-9 * fr.solid.scale**2
        # the outline of the shared face is made of the same vertices on both sides
        assert len(pair_verts[(a, b)] & pair_verts[(b, a)]) >= 3
    assert np.all(faces.surface_id[~cut] >= 0) and np.all(faces.surface_id[cut] == -1)


def test_decomposition_hulls_cover_the_shard_and_stay_in_its_cell(fractured):
    name, mesh, fr = fractured
    sites = fr.sites
    scale = fr.solid.scale
    excesses = []
    for s in fr.shards:
        hulls = s.collision_hulls
        if s.convex:
            assert len(hulls) == 1
            continue
        excess, coverage = hull_quality(s.points, _fan(s.face_counts, s.face_indices), hulls)
        assert coverage >= 1 - 1e-6  # no part of the shard without a collider (to hull rounding)
        excesses.append(excess)
        # each piece is within 10 % of its hull unless the split depth ran out first
        assert -1e-9 <= excess <= 0.3, f"{name} shard {s.index}: hull excess {excess}"
        pts = np.vstack(hulls)
        d = np.linalg.norm(pts[:, None, :] - sites[None], axis=2)
        own = d[:, s.site_index]
        assert np.all(own <= d.min(axis=1) + 1e-9 * scale), "a collider hull reaches into another cell"
    if excesses:
        assert np.median(excesses) <= 0.05


def test_a_cell_spanning_two_bodies_gives_two_shards():
    mesh = two_bodies_mesh()
    fr = uf.fracture(mesh, sites=[[0.0, 0.0, 0.0]])
    assert len(fr) == 2
    assert [s.site_index for s in fr.shards] == [0, 0]
    assert abs(fr.volume - mesh.volume) <= 1e-9 * mesh.volume
    assert all(len(s.neighbors) == 0 for s in fr.shards)


def test_sites_outside_the_mesh_are_refused():
    with pytest.raises(uf.InputError, match="outside the mesh"):
        uf.fracture(torus_mesh(), sites=[[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # the second is in the hole


@pytest.mark.parametrize("name", ["torus", "l_block", "holed", "two_bodies"])
def test_built_stage_passes_validators_parser_and_stagecheck(tmp_path, name):
    from pxr import Usd

    src = mesh_stage(tmp_path / f"{name}.usda", MESHES[name]())
    out = str(tmp_path / f"{name}.fractured.usda")
    summary = uf.build(str(src), 40, out=out)
    assert_stage_ok(out, summary["shards"], convex=False)
    stage = Usd.Stage.Open(out)
    decomposed = 0
    for prim in stage.GetPrimAtPath(summary["root"]).GetChildren():
        if prim.GetTypeName() != "Mesh":
            continue
        approx = prim.GetAttribute("physics:approximation").Get()
        counts = prim.GetAttribute("usdfracture:hulls:counts").Get()
        if approx == "convexDecomposition":
            decomposed += 1
            assert prim.HasAPI("UsdFractureHullsAPI") and len(counts) >= 1
            assert sum(counts) == len(prim.GetAttribute("usdfracture:hulls:points").Get())
        else:
            assert counts is None
    if name == "torus":  # its concave inner surface leaves non-convex shards
        assert decomposed > 0
    if name == "two_bodies":  # a cube and a ball: every piece of them is convex
        assert decomposed == 0


def test_scanned_mesh_file_builds_and_is_deterministic(tmp_path):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()  # same names: the bonds sidecar is named after the output
    a, b = str(tmp_path / "a" / "o.usda"), str(tmp_path / "b" / "o.usda")
    summary = uf.build(shipped_scan_path(), 30, out=a, seed=3)
    uf.build(shipped_scan_path(), 30, out=b, seed=3)
    assert open(a, "rb").read() == open(b, "rb").read()
    assert_stage_ok(a, summary["shards"], convex=False)
    assert summary["shards"] >= 30


def test_repair_closes_a_mesh_with_a_hole_and_says_so(tmp_path):
    box = trimesh.creation.box()
    box.faces = box.faces[:-1]  # one triangle missing
    src = mesh_stage(tmp_path / "holey.usda", box)
    with pytest.raises(uf.InputError, match=r"not closed \(3 open edges.*--repair may fix it"):
        uf.build(str(src), 5, out=str(tmp_path / "o.usda"))
    summary = uf.build(str(src), 5, out=str(tmp_path / "o.usda"), repair=True)
    assert any("filled holes" in c for c in summary["repairs"])
    assert abs(summary["volume"] - 1.0) < 1e-6


@pytest.mark.parametrize("name", ["l_block", "holed"])
def test_non_convex_assets_pass_verify(tmp_path, name):
    pytest.importorskip("pybullet")
    from usdfracture.bullet.verify import verify

    src = mesh_stage(tmp_path / f"{name}.usda", MESHES[name]())
    out = str(tmp_path / f"{name}.fractured.usda")
    uf.build(str(src), 40, out=out)
    report = verify(out)
    assert report["ok"], [c for c in report["checks"] if not c["ok"]]


def test_decomposed_shards_load_as_compounds_that_start_touching(tmp_path):
    """A torus: the stored hulls become one PyBullet compound per shard, and no two bodies start
    interpenetrated (margin-shrunk hulls; compounds as multibody bases, see loader)."""
    pytest.importorskip("pybullet")
    from pxr import Usd

    from usdfracture.bullet import load
    from usdfracture.bullet.quiet import pybullet
    from usdfracture.bullet.verify import verify

    src = mesh_stage(tmp_path / "torus.usda", torus_mesh())
    out = str(tmp_path / "torus.fractured.usda")
    uf.build(str(src), 30, out=out)
    stage = Usd.Stage.Open(out)
    pb = pybullet()
    client = pb.connect(pb.DIRECT)
    try:
        scene = load(stage, client)
        compounds = 0
        for path, body in scene.bodies.items():
            counts = stage.GetPrimAtPath(path).GetAttribute("usdfracture:hulls:counts").Get()
            assert body.shapes == (len(counts) if counts is not None else 1)
            compounds += body.shapes > 1
        assert compounds > 0
    finally:
        pb.disconnect(client)
    report = {c["name"]: c for c in verify(out)["checks"]}
    assert report["initial interpenetration m"]["ok"] and report["zero-g drift m"]["ok"]
    assert report["finite"]["ok"] and report["drop energy gain J"]["ok"]


@pytest.mark.parametrize("name", ["torus", "cube"])
def test_source_faces_keep_the_source_uvs(tmp_path, name):
    """st = (x, y) authored per vertex on a flat-faced mesh (linear on each triangle, so the exact
    value at any surface point is its x, y); cut faces get box-projected UVs."""
    from pxr import Sdf, Usd, UsdGeom, Vt

    mesh = torus_mesh(around=24, across=12) if name == "torus" else trimesh.creation.box()
    src = mesh_stage(tmp_path / f"{name}.usda", mesh)
    stage = Usd.Stage.Open(str(src))
    prim = stage.GetPrimAtPath("/World/Rock")
    UsdGeom.PrimvarsAPI(prim).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex).Set(
        Vt.Vec2fArray.FromNumpy(np.asarray(mesh.vertices, np.float32)[:, :2]))
    stage.Save()
    out = str(tmp_path / "o.usda")
    uf.build(str(src), 20, out=out)
    stage = Usd.Stage.Open(out)
    checked = 0
    for shard in stage.GetPrimAtPath("/World/Rock_fractured").GetChildren():
        if shard.GetTypeName() != "Mesh":
            continue
        m = UsdGeom.Mesh(shard)
        pts = np.array(m.GetPointsAttr().Get())
        idx = np.array(m.GetFaceVertexIndicesAttr().Get())
        counts = np.array(m.GetFaceVertexCountsAttr().Get())
        st = corner_values(shard, "st")
        face = np.repeat(np.arange(len(counts)), counts)
        interior = shard.GetChild("interior")
        cut = np.zeros(len(counts), bool)
        if interior:
            cut[np.array(UsdGeom.Subset(interior).GetIndicesAttr().Get())] = True
        elif shard.GetRelationship("material:binding").GetTargets()[0].name == "Interior":
            cut[:] = True
        surface_slots = ~cut[face]
        assert np.allclose(st[surface_slots], pts[idx[surface_slots], :2], atol=1e-5)
        checked += surface_slots.sum()
    assert checked > 0


def test_glued_scanned_mesh_in_50_shards_of_seed_0_passes_verify(tmp_path):
    """The bunny's curved base: loose shards slump apart (standing fails); glued, it stands."""
    pytest.importorskip("pybullet")
    from usdfracture.bullet.verify import verify

    out = str(tmp_path / "bunny.usda")
    uf.build(shipped_scan_path(), 50, out=out, seed=0)  # at 40 shards two small bonds break standing
    report = verify(out)
    assert report["ok"], [c for c in report["checks"] if not c["ok"]]


@pytest.mark.parametrize("make", [lambda tm: tm.box(2.0), lambda tm: tm.uv_sphere(12, 24), lambda tm: tm.cylinder(3.0, 20),
                                  lambda tm: tm.cone(0.5, 16), lambda tm: tm.capsule(1.5, 12, 18)])
def test_triangle_mesh_agrees_with_trimesh(make):
    """The light mesh of USD prims against trimesh's own computation of the same arrays: closed,
    consistently and outward wound, same volume and vertex normals."""
    from usdfracture.geometry import trianglemesh

    mesh = make(trianglemesh)
    other = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    assert mesh.is_watertight and other.is_watertight
    assert mesh.is_winding_consistent and other.is_winding_consistent
    assert mesh.volume > 0 and mesh.volume == pytest.approx(other.volume, rel=1e-12)
    np.testing.assert_allclose(mesh.vertex_normals, other.vertex_normals, atol=1e-12)
    np.testing.assert_allclose(mesh.face_normals, other.face_normals, atol=1e-12)
    flipped = mesh.copy()
    flipped.faces[0] = flipped.faces[0][::-1]
    assert not flipped.is_winding_consistent and flipped.is_watertight
    open_ = trianglemesh.TriangleMesh(mesh.vertices, mesh.faces[1:])
    assert not open_.is_watertight


def test_a_boolean_that_loses_face_ids_is_an_error_not_an_asset_without_bonds():
    """manifold3d 3.0.x returned triangles without the ids of the faces they lie on: the bonds and
    the interior material are read from those ids, so wrong ids must stop the build."""
    from usdfracture.geometry.clip import check_face_ids, triangle_normals
    from usdfracture.errors import FractureError

    box = trimesh.creation.box()
    points, triangles = np.asarray(box.vertices), np.asarray(box.faces)
    ids = np.arange(len(triangles))
    normals = triangle_normals(points, triangles)
    check_face_ids(points, triangles, ids, ids, normals)  # the ids as they should come back
    for lost in (np.zeros_like(ids), np.roll(ids, 2), ids + 100):
        with pytest.raises(FractureError, match="manifold3d .* did not keep the face ids.*3.1 or newer"):
            check_face_ids(points, triangles, lost, ids, normals)


def test_a_sliver_whose_normal_is_rounding_does_not_fail_the_face_id_check():
    """A boolean can leave a sliver on a large mesh (measured: twice its area 1.8e-11 of its longest
    edge squared, normal reversed, on a torus of radius 50 m): its normal says nothing, so only its
    id is checked; a wrong id on it, or any wrong id elsewhere, still stops the build."""
    from usdfracture.errors import FractureError
    from usdfracture.geometry.clip import check_face_ids, triangle_normals

    box = trimesh.creation.box(extents=(100.0, 100.0, 100.0))
    points, triangles = np.asarray(box.vertices), np.asarray(box.faces)
    ids = np.arange(len(triangles))
    normals = triangle_normals(points, triangles)
    a, b = points[triangles[0, 0]], points[triangles[0, 1]]  # on face 0's plane, wound the other way
    sliver_points = np.vstack([points, a + (b - a) * 0.5 + np.cross(normals[0], b - a) * 1e-12])
    sliver = np.array([[triangles[0, 1], triangles[0, 0], len(points)]])
    check_face_ids(sliver_points, np.vstack([triangles, sliver]), np.r_[ids, 0], ids, normals)
    with pytest.raises(FractureError, match="did not keep the face ids"):
        check_face_ids(sliver_points, np.vstack([triangles, sliver]), np.r_[ids, 99], ids, normals)
    with pytest.raises(FractureError, match="did not keep the face ids"):
        check_face_ids(points, triangles, np.roll(ids, 2), ids, normals)
