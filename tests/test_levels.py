"""Fracture levels: chunks of shards, each level's bonds at their own strength, and the
``fractureLevel`` variant set that chooses chunk or shard bodies."""
import os
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import usdfracture as uf
from sources import cube_stage
from usdcheck import parsed_physics, stagecheck, stagecheck_available, validator_errors
from usdfracture.errors import InputError
from usdfracture.mechanics.levels import bond_levels, chunk_levels

ROOT = "/World/Cube_fractured"


def _graph(n: int, seed: int):
    """n random points in a unit cube and their Delaunay edges (a connected bond graph)."""
    from scipy.spatial import Delaunay

    points = np.random.default_rng(seed).random((n, 3))
    edges = set()
    for simplex in Delaunay(points).simplices:
        for i in range(4):
            for j in range(i + 1, 4):
                edges.add((min(simplex[i], simplex[j]), max(simplex[i], simplex[j])))
    return points, np.array(sorted(edges), np.int64)


def _connected(members: np.ndarray, pairs: np.ndarray) -> bool:
    """Whether the leaves ``members`` are connected through the bonds among them."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    inside = np.isin(pairs, members).all(axis=1)
    local = {int(m): k for k, m in enumerate(members)}
    rows = [local[int(a)] for a in pairs[inside, 0]]
    cols = [local[int(b)] for b in pairs[inside, 1]]
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(members), len(members)))
    return connected_components(graph, directed=False)[0] == 1


@settings(max_examples=25, deadline=None)
@given(n=st.integers(12, 120), levels=st.integers(2, 3), seed=st.integers(0, 2**16))
def test_chunks_cover_every_leaf_once_are_connected_nest_and_count_as_asked(n, levels, seed):
    points, pairs = _graph(n, seed)
    chunks = max(2, n // 8)
    if levels == 3 and chunks * 2 >= n:
        chunks = 2
    tree = chunk_levels(points, pairs, levels, chunks, seed)
    assert tree.chunk_of_leaf.shape == (levels - 1, n)
    assert len(np.unique(tree.chunks)) == chunks
    for level, row in enumerate(tree.chunk_of_leaf):
        counts = np.unique(row)
        assert np.array_equal(counts, np.arange(len(counts)))  # numbered 0 .. c - 1, none empty
        for c in counts:
            assert _connected(np.flatnonzero(row == c), pairs), (level, c)
        if level:  # a chunk of this level lies inside one chunk of the level above
            above = tree.chunk_of_leaf[level - 1]
            assert all(len(np.unique(above[row == c])) == 1 for c in counts)
    # a bond's level: the first level whose chunks it joins
    for (a, b), level in zip(pairs, tree.bond_level):
        first = next((lv + 1 for lv, row in enumerate(tree.chunk_of_leaf) if row[a] != row[b]), levels)
        assert level == first
    again = chunk_levels(points, pairs, levels, chunks, seed)
    assert np.array_equal(again.chunk_of_leaf, tree.chunk_of_leaf)


def test_bond_levels_of_a_hand_made_tree():
    chunk_of_leaf = np.array([[0, 0, 0, 1, 1], [0, 0, 1, 2, 2]])
    pairs = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    assert bond_levels(chunk_of_leaf, pairs).tolist() == [3, 2, 1, 3]


def test_union_mass_properties_are_the_polyhedral_integral_of_the_union():
    """Chunks' volume, centre of mass and inertia by the parallel-axis sum of their leaves against
    the closed-form integral of all their leaves' faces at once, to 1e-12."""
    from usdfracture.geometry.mass import polyhedra_mass_properties, union_mass_properties
    from usdfracture.geometry.solids import Box

    fr = uf.fracture(Box([1.0, 0.6, 0.4]), 40, seed=3)
    group = np.arange(40) % 5
    volume, com, inertia = union_mass_properties(fr.volumes, fr.centers_of_mass, fr.inertia_tensors, group, 5)
    tris, owner = fr.faces.triangles()
    whole_v, whole_c, whole_i = polyhedra_mass_properties(fr.vertices, tris, group[fr.faces.shard[owner]], 5,
                                                          np.zeros((5, 3)))
    np.testing.assert_allclose(volume, whole_v, rtol=1e-12)
    np.testing.assert_allclose(com, whole_c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(inertia, whole_i, rtol=0, atol=1e-12 * np.abs(whole_i).max())
    assert abs(volume.sum() - 0.24) < 1e-15


def _with_level(path: str, level: str) -> str:
    """A layer over the asset at ``path`` that selects its ``fractureLevel`` variant ``level``."""
    from pxr import Sdf, Usd

    asset = Usd.Stage.Open(path)
    out = f"{os.path.splitext(path)[0]}.{level}.usda"
    layer = Sdf.Layer.CreateNew(out)
    layer.subLayerPaths.append(os.path.basename(path))
    for key in ("upAxis", "metersPerUnit", "kilogramsPerUnit"):
        layer.pseudoRoot.SetInfo(key, asset.GetRootLayer().pseudoRoot.GetInfo(key))
    layer.defaultPrim = asset.GetDefaultPrim().GetName()
    spec = Sdf.CreatePrimInLayer(layer, ROOT)
    spec.variantSelections["fractureLevel"] = level
    layer.Save()
    return out


@pytest.fixture(scope="module")
def wall(tmp_path_factory):
    """A 2 x 0.3 x 1 m wall of 120 shards in 8 chunks, mortar 10x weaker than the blocks."""
    folder = tmp_path_factory.mktemp("levels")
    src = cube_stage(str(folder / "wall.usda"), scale=(2.0, 0.3, 1.0))
    out = str(folder / "wall.fractured.usdc")
    summary = uf.build(src, 120, out=out, seed=4, density=2000, levels=2, chunks=8, level_strength=(1e5, 1e6))
    return out, summary


def test_both_variants_are_valid_assets_with_the_chunks_or_the_shards_as_bodies(wall):
    path, summary = wall
    assert summary["shards"] == 120
    for level, bodies in (("chunks", 8), ("shards", 120)):
        stage_path = _with_level(path, level)
        assert validator_errors(stage_path) == []
        found, approx = parsed_physics(stage_path)
        assert len(found) == bodies, level
        assert approx == {"convexHull": 120}, level  # a chunk collides as its leaves' hulls
        from pxr import Usd, UsdPhysics

        stage = Usd.Stage.Open(stage_path)
        for body in found:  # no rigid body inside another
            prim = stage.GetPrimAtPath(body).GetParent()
            while prim:
                assert not prim.HasAPI(UsdPhysics.RigidBodyAPI), (level, body)
                prim = prim.GetParent()
        if stagecheck_available():
            code, output = stagecheck(stage_path, "--shards", "120")
            assert code == 0, (level, output)


def test_a_chunk_body_carries_the_mass_of_the_union_of_its_shards(wall):
    """Each chunk's authored mass, centre of mass and inertia against trimesh's integral of its
    shards' meshes as stored, at the recorded density (float32 attributes: 1e-6)."""
    import trimesh
    from pxr import Gf, Usd, UsdGeom, UsdPhysics

    stage = Usd.Stage.Open(wall[0])
    root = stage.GetPrimAtPath(ROOT)
    density = root.GetAttribute("usdfracture:density").Get()
    chunks = [c for c in root.GetChildren() if c.GetName().startswith("Chunk_")]
    assert len(chunks) == 8
    total = 0.0
    for chunk in chunks:
        meshes = []
        for leaf in chunk.GetChildren():
            if not leaf.IsA(UsdGeom.Mesh):
                continue
            m = UsdGeom.Mesh(leaf)
            counts = np.asarray(m.GetFaceVertexCountsAttr().Get())
            idx = np.asarray(m.GetFaceVertexIndicesAttr().Get())
            faces, k = [], 0
            for c in counts:
                faces += [[idx[k], idx[k + j], idx[k + j + 1]] for j in range(1, c - 1)]
                k += c
            meshes.append(trimesh.Trimesh(np.asarray(m.GetPointsAttr().Get(), float), faces, process=False))
        union = trimesh.util.concatenate(meshes)
        union.density = density
        api = UsdPhysics.MassAPI(chunk)
        mass = api.GetMassAttr().Get()
        assert mass == pytest.approx(union.mass, rel=1e-6)
        np.testing.assert_allclose(api.GetCenterOfMassAttr().Get(), union.center_mass, atol=1e-6)
        q = api.GetPrincipalAxesAttr().Get()
        r = np.array(Gf.Matrix3d().SetRotate(Gf.Quatd(q.GetReal(), Gf.Vec3d(q.GetImaginary()))))  # rows: axes
        tensor = r.T @ np.diag(api.GetDiagonalInertiaAttr().Get()) @ r
        np.testing.assert_allclose(tensor, union.moment_inertia, rtol=0, atol=1e-5 * np.abs(union.moment_inertia).max())
        total += mass
    assert total == pytest.approx(2000 * 0.6, rel=1e-6)


def test_info_prints_the_tree(wall):
    from usdfracture.usd.info import stage_info

    tree = stage_info(wall[0])[ROOT]["levels"]
    info = stage_info(wall[0])[ROOT]
    assert tree["levels"] == 2 and tree["chunks"] == 8 and tree["fractureLevel"] == "chunks"
    assert sum(tree["bonds_per_level"]) == info["bonds"] == stage_info(_with_level(wall[0], "shards"))[ROOT]["bonds"]
    per_chunk = tree["shards_per_chunk"]
    assert 1 <= per_chunk["min"] <= per_chunk["median"] <= per_chunk["max"] < 120
    assert tree["level_strength_pa"] == [1e5, 1e6]
    assert tree["bodies"] == 8 and 7 <= tree["joints"] < 8 * 7 / 2 + 1


@pytest.mark.parametrize("bad, message", [
    (dict(levels=2, glue=False), "needs glue"),
    (dict(chunks=4), "only applies with --levels"),
    (dict(levels=2, level_strength=(1e5,)), "needs 2 values"),
    (dict(levels=2, level_strength=(1e5, -1)), "--level-strength"),
    (dict(levels=2, chunks=40), "--chunks"),
    (dict(levels=2, variants=2), "cannot be combined"),
    (dict(levels=9), "--levels"),
    (dict(levels=2, level_strength="1e5,1e6"), "takes a sequence"),
])
def test_bad_level_options_are_refused_before_any_work(tmp_path, bad, message):
    src = cube_stage(str(tmp_path / "c.usda"))
    out = tmp_path / "c.fractured.usdc"
    with pytest.raises(InputError, match=message):
        uf.build(src, 40, out=str(out), **bad)
    assert not out.exists()


def test_preview_colours_each_chunk_and_is_the_same_bytes_twice(wall, tmp_path):
    pytest.importorskip("matplotlib")
    from usdfracture.usd.preview import preview

    first, second = str(tmp_path / "a.png"), str(tmp_path / "b.png")
    preview([wall[0]], first, by="chunk")
    preview([wall[0]], second, by="chunk")
    assert open(first, "rb").read() == open(second, "rb").read()
    with pytest.raises(InputError, match="--by"):
        preview([wall[0]], first, by="level")


def test_a_manifest_sets_the_levels_of_each_asset(tmp_path):
    from usdfracture.usd.info import stage_info

    cube_stage(str(tmp_path / "a.usda"))
    (tmp_path / "m.csv").write_text('source,n,levels,chunks,level_strength\na.usda,40,2,4,"1e5,1e6"\n')
    uf.batch([str(tmp_path / "m.csv")], str(tmp_path / "out"), workers=0)
    tree = stage_info(str(tmp_path / "out" / "a.fractured.usdc"))[ROOT]["levels"]
    assert tree["chunks"] == 4 and tree["level_strength_pa"] == [1e5, 1e6]
    (tmp_path / "bad.csv").write_text('source,n,levels,level_strength\na.usda,40,2,"1e5,x"\n')
    with pytest.raises(InputError, match="level_strength must be numbers"):
        uf.batch([str(tmp_path / "bad.csv")], str(tmp_path / "out2"), workers=0)


pytest.importorskip("pybullet")


def _hit(path: str, level: str | None, seconds: float = 0.2) -> list:
    """The bonds (table rows) broken, in order, when a 20 kg ball at 12 m/s hits the middle of the
    asset's -Y face in zero gravity (the cluster model)."""
    from pxr import Usd

    from usdfracture.bullet import load
    from usdfracture.bullet.quiet import pybullet
    from usdfracture.bullet.simulate import Settings, configure, fire_projectile, run

    stage = Usd.Stage.Open(_with_level(path, level) if level else path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load(stage)
    with scene:
        settings = Settings(iterations=50)
        configure(scene, settings)
        pybullet().setGravity(0, 0, 0, physicsClientId=scene.client)
        fire_projectile(scene, [0.2, -0.15, 0.55], [0.0, 12.0, 0.0], mass=20.0, radius=0.12)
        run(scene, seconds, settings)
        return [int(p.rsplit("_", 1)[1]) for _, p in scene.glue.broken_log]


def _levels_of(path: str) -> np.ndarray:
    from pxr import Usd

    stage = Usd.Stage.Open(path)
    return np.asarray(stage.GetPrimAtPath(f"{ROOT}/Bonds").GetAttribute("usdfracture:bonds:level").Get())


@pytest.fixture(scope="module")
def walls(tmp_path_factory):
    """The same 50-shard wall flat and with two levels of 5 chunks at three pairs of strengths."""
    folder = tmp_path_factory.mktemp("walls")
    src = cube_stage(str(folder / "wall.usda"), scale=(2.0, 0.3, 1.0))
    out = {"flat": str(folder / "flat.usdc")}
    uf.build(src, 50, out=out["flat"], seed=2, strength=3e5)
    for name, strengths in (("equal", (3e5, 3e5)), ("mortar", (3e3, 3e8)), ("blocks", (3e8, 3e3))):
        out[name] = str(folder / f"{name}.usdc")
        uf.build(src, 50, out=out[name], seed=2, strength=3e5, levels=2, chunks=5, level_strength=strengths)
    return out


def test_levels_at_equal_strengths_break_what_the_flat_asset_breaks(walls):
    flat = _hit(walls["flat"], None)
    assert flat  # the hit breaks bonds
    assert _hit(walls["equal"], "shards") == flat


def test_weak_mortar_breaks_only_between_chunks_and_weak_blocks_only_inside_them(walls):
    for name, expected in (("mortar", 1), ("blocks", 2)):
        broken = _hit(walls[name], "shards")
        levels = _levels_of(walls[name])
        assert broken, name
        assert set(levels[broken].tolist()) == {expected}, name


def test_the_chunks_variant_breaks_chunk_joints_and_keeps_momentum(walls):
    """In the chunks variant the bodies are the chunks and the joints the chunk interfaces; the
    hit splits them, the world's linear momentum staying the ball's to 1e-9."""
    from pxr import Usd
    from test_momentum import kinetic_energy, world_momentum

    from usdfracture.bullet import load
    from usdfracture.bullet.quiet import pybullet
    from usdfracture.bullet.simulate import Settings, configure, fire_projectile

    stage = Usd.Stage.Open(walls["mortar"])
    scene = load(stage)
    with scene:
        assert len(scene.dynamic) == 5
        configure(scene, Settings(iterations=50))
        pybullet().setGravity(0, 0, 0, physicsClientId=scene.client)
        fire_projectile(scene, [0.2, -0.15, 0.55], [0.0, 12.0, 0.0], mass=20.0, radius=0.12)
        p0, _ = world_momentum(scene.client)
        e0 = kinetic_energy(scene.client)
        for _ in range(60):
            scene.step()
            p, _ = world_momentum(scene.client)
            np.testing.assert_allclose(p, p0, rtol=0, atol=1e-9 * np.linalg.norm(p0))
            assert kinetic_energy(scene.client) <= e0 * (1 + 1e-9)  # splits make no energy
        assert scene.glue.broken_log


def test_impulses_that_release_chunks_change_the_momentum_by_exactly_the_impulses(walls):
    """Impulses on every shard of the weak-mortar wall (shards variant, zero gravity) release its
    chunks: the world's linear and angular momentum change by the impulses' sum and moments, to 1e-9."""
    from pxr import Usd
    from test_momentum import world_momentum

    from usdfracture.bullet import load
    from usdfracture.bullet.quiet import pybullet
    from usdfracture.bullet.simulate import Settings, configure

    stage = Usd.Stage.Open(_with_level(walls["mortar"], "shards"))
    scene = load(stage)
    with scene:
        configure(scene, Settings(iterations=50))
        pybullet().setGravity(0, 0, 0, physicsClientId=scene.client)
        bodies = scene.dynamic
        pos, _ = scene.base_poses(bodies)
        impulses = np.random.default_rng(1).normal(size=(len(bodies), 3)) * np.array([b.mass for b in bodies])[:, None]
        p0, l0 = world_momentum(scene.client)
        scene.apply_impulses(list(zip(bodies, impulses)))
        p1, l1 = world_momentum(scene.client)
        scale = np.linalg.norm(impulses, axis=1).sum()
        np.testing.assert_allclose(p1 - p0, impulses.sum(0), rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(l1 - l0, np.cross(pos, impulses).sum(0), rtol=0, atol=1e-9 * scale * 2.0)
        levels = _levels_of(walls["mortar"])
        broken = [int(p.rsplit("_", 1)[1]) for _, p in scene.glue.broken_log]
        assert len(scene.glue.pieces()) > 1 and set(levels[broken].tolist()) == {1}


@pytest.mark.parametrize("model", ["cluster", "joints"])
def test_a_two_chunk_cantilever_breaks_at_its_interface_at_the_closed_form_level_strength(tmp_path, model):
    """A 2 x 0.2 x 0.2 m bar of 10 shards in 2 chunks, held at one end: the interface carries the
    moment of the bar beyond it, w L'^2 / 2, and cracks when 3 rho g L'^2 / h reaches the level-1
    strength; the blocks (level 2) are 100x stronger."""
    from pxr import Usd, UsdPhysics
    from structures import G, RHO, bar, broken_bonds

    length, h, n = 2.0, 0.2, 10
    probe = bar(str(tmp_path), "probe", (length, h, h), n, 0, levels=2, chunks=2)  # where the chunks meet
    stage = Usd.Stage.Open(probe)
    table = stage.GetPrimAtPath(f"{ROOT}/Bonds")
    levels = np.asarray(table.GetAttribute("usdfracture:bonds:level").Get())
    interface = int(np.flatnonzero(levels == 1)[0])
    assert (levels == 1).sum() == 1
    lever = length / 2 - table.GetAttribute("usdfracture:bonds:centroid").Get()[interface][0]  # to the free end
    critical = 3 * RHO * G * lever**2 / h
    for factor, expect in ((0.95, True), (1.05, False)):
        path = bar(str(tmp_path), f"two{factor}", (length, h, h), n, 0, levels=2, chunks=2,
                   level_strength=(factor * critical, 100 * critical))
        stage = Usd.Stage.Open(path)
        with Usd.EditContext(stage, stage.GetRootLayer()):
            held = next(c.GetChild("Shard_0000") for c in stage.GetPrimAtPath(ROOT).GetChildren()
                        if c.GetChild("Shard_0000"))
            stage.GetPrimAtPath(ROOT).GetVariantSets().GetVariantSet("fractureLevel").SetVariantSelection("shards")
            UsdPhysics.RigidBodyAPI(held).CreateKinematicEnabledAttr(True)
        stage.Save()
        assert broken_bonds(path, model) == ([interface] if expect else []), (factor, lever)

