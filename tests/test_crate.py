"""The crate writer: its layers read back by OpenUSD as the very layers OpenUSD writes from the same
specs, byte for byte the same on every run; its integer coding against an independent decoder."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
import cratefile
from sources import l_block_mesh, mesh_stage, prim_stage, torus_mesh

from usdfracture.usd import author, crate
from usdfracture.fracture import fracture
from usdfracture.geometry.detail import Noise, roughen
from usdfracture.usd.shardcrate import write_block_crate
from sdfshards import write_block_layer

from usdfracture.usd.shardspecs import ShardParent, parent_spec_in
from usdfracture.usd.shardtable import shard_kinds
from usdfracture.usd.source import load_source

EXAMPLE = "examples/cube.usda"
META = {"metersPerUnit": 0.01, "kilogramsPerUnit": 1.0, "upAxis": "Y"}


def _block(path, n, seed=0, noise=None):
    """The first ShardBlock of a fracture of the solid in ``path`` (detailed: with ``noise``)."""
    source = load_source(str(path), None)
    fr = fracture(source.solid, n, seed=seed)
    if noise is not None:
        fr = roughen(fr, Noise(noise).check(), seed)
    root = f"{source.parent_path}/X_fractured"
    materials = (f"{root}/Looks/Interior", source.render_material or f"{root}/Looks/Surface")
    return next(iter(author.shard_blocks(fr, source, 1000.0, materials)))


def _text(path) -> str:
    from pxr import Sdf

    return Sdf.Layer.OpenAsAnonymous(str(path)).ExportToString()


def _sources(tmp_path):
    return {
        "cube with a physics material": EXAMPLE,
        "sphere (smooth: face-varying normals)": prim_stage(tmp_path / "sphere.usda", "Sphere"),
        "L block of triangles (indexed flat normals, hulls)": mesh_stage(tmp_path / "l.usda", l_block_mesh()),
        "torus (non-convex cells)": mesh_stage(tmp_path / "torus.usda", torus_mesh(around=24, across=12)),
    }


@pytest.mark.parametrize("holder", [ShardParent("/World/X_fractured"), ShardParent("/World/X_fractured", "pattern", "seed3")],
                         ids=["prim", "variant"])
def test_same_layer_as_openusd_writes(tmp_path, holder):
    """Every kind of shard (one material or both, flat, indexed or face-varying normals, convex or
    hull-decomposed, with or without a physics material) under a prim or in a variant."""
    kinds = set()
    for name, path in _sources(tmp_path).items():
        block = _block(path, 60)
        kinds |= set(shard_kinds(block.data, block.convex, block.physics is not None))
        ours, theirs = tmp_path / "ours.usdc", tmp_path / "theirs.usdc"
        write_block_crate(block, holder, META, str(ours))
        write_block_layer(block, holder, META, str(theirs))
        assert _text(ours) == _text(theirs), name
    for flag in ("hulls", "mixed", "face_varying", "indexed", "physics"):  # each property kind was met
        assert {getattr(k, flag) for k in kinds} == {False, True}, flag


@pytest.mark.parametrize("holder", [ShardParent("/World/X_fractured"), ShardParent("/World/X_fractured", "pattern", "seed3")],
                         ids=["prim", "variant"])
def test_same_layer_as_openusd_writes_for_detailed_shards(tmp_path, holder):
    """Detailed shards (rough cut faces): an Xform body, its render Mesh (normals smooth within each
    cut face) and its planar cell as a guide collider, from convex, curved and non-convex sources."""
    for name, path in _sources(tmp_path).items():
        block = _block(path, 12, seed=2, noise=0.1)
        ours, theirs = tmp_path / "ours.usdc", tmp_path / "theirs.usdc"
        write_block_crate(block, holder, META, str(ours))
        write_block_layer(block, holder, META, str(theirs))
        assert _text(ours) == _text(theirs), name


@pytest.mark.parametrize("n", [1, 2, 5])
def test_same_layer_for_a_few_shards(tmp_path, n):
    """One shard (the whole cube: surface faces only), two and five."""
    block = _block(EXAMPLE, n, seed=n)
    ours, theirs = tmp_path / "ours.usdc", tmp_path / "theirs.usdc"
    write_block_crate(block, ShardParent("/World/X_fractured"), META, str(ours))
    write_block_layer(block, ShardParent("/World/X_fractured"), META, str(theirs))
    assert _text(ours) == _text(theirs)


def test_layer_bytes_repeat_and_open_in_a_stage(tmp_path):
    block = _block(EXAMPLE, 200, seed=5)
    a, b = tmp_path / "a.usdc", tmp_path / "b.usdc"
    write_block_crate(block, ShardParent("/World/X_fractured"), META, str(a))
    write_block_crate(block, ShardParent("/World/X_fractured"), META, str(b))
    assert a.read_bytes() == b.read_bytes()
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(a))
    meshes = [p for p in stage.TraverseAll() if p.IsA(UsdGeom.Mesh)]  # under "over" prims
    assert len(meshes) == 200
    points = np.asarray(UsdGeom.Mesh(meshes[7]).GetPointsAttr().Get())
    d = block.data
    np.testing.assert_array_equal(points, d.points[d.point_start[7]:d.point_start[8]])
    assert stage.GetPrimAtPath("/World/X_fractured/" + block.names[7]).GetAttribute(
        "physics:principalAxes").Get().GetReal() == pytest.approx(float(block.quats[7][0]))


def _decode(data: bytes, n: int) -> list:
    """A compressed integer list read back by the test-side reader (``cratefile``)."""
    return cratefile.decode_ints(cratefile.decompress(data, 4 + (2 * n + 7) // 8 + 4 * n), n)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-2**31, 2**31 - 1), max_size=300))
def test_integer_coding_reads_back(values):
    assert _decode(crate.encode_ints(np.array(values, np.int64)), len(values)) == values


@settings(max_examples=100, deadline=None)
@given(st.lists(st.lists(st.integers(-2**31, 2**31 - 1), min_size=1, max_size=40), min_size=1, max_size=8))
def test_integer_coding_of_many_runs_at_once(runs):
    """Runs coded together are each coded as alone (the int arrays of many shards at once)."""
    starts = np.cumsum([0, *map(len, runs)])
    codings, at = crate.int_coding(np.concatenate(runs).astype(np.int64), starts)
    for run, a, b in zip(runs, at[:-1], at[1:]):
        assert cratefile.decode_ints(codings[a:b].tobytes(), len(run)) == run


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.sampled_from([0, 1, 2**20, 2**31 - 1, 2**32 - 1]),
                          st.integers(0, 2**32 - 1)), min_size=1, max_size=60))
def test_distinct_rows_in_the_order_first_seen(rows):
    """Fields and field sets are deduplicated by ``_first_seen``: its 64-bit keys, packed from
    several columns, against a dict."""
    first, index = crate._first_seen(list(np.array(rows, np.int64).T))
    seen: dict = {}
    for i, row in enumerate(rows):
        seen.setdefault(row, (len(seen), i))
    assert first.tolist() == [i for _, i in seen.values()]
    assert index.tolist() == [seen[row][0] for row in rows]


def test_integer_coding_of_field_set_ends():
    """Field sets end with ~0 (an unsigned 32-bit value), read back as its 32 bits."""
    values = np.array([0, 1, crate._NO_FIELD, 2, crate._NO_FIELD], np.int64)
    assert [v % 2**32 for v in _decode(crate.encode_ints(values), 5)] == values.tolist()


def _sdf_joints_layer(path, metadata, root, blocks, variant_set):
    """The joints layer authored through Sdf: the reference ``bondlayer`` is held to."""
    from pxr import Gf, Sdf

    from usdfracture.usd.bondlayer import bond_names

    layer = Sdf.Layer.CreateAnonymous(".usdc")
    for key, value in metadata.items():
        layer.pseudoRoot.SetInfo(key, value)
    T = Sdf.ValueTypeNames
    for joints in blocks:  # "over" prims down to the scope, as the shard layers' holders are made
        holder = parent_spec_in(layer, ShardParent(root, variant_set, joints.variant if variant_set else None))
        scope = Sdf.PrimSpec(holder, joints.scope[0], Sdf.SpecifierOver)
        for name, (a, b), f, t, c in zip(bond_names(len(joints.pairs)), joints.pairs, joints.force, joints.torque,
                                         joints.centroid):
            joint = Sdf.PrimSpec(scope, name, Sdf.SpecifierDef, "PhysicsFixedJoint")
            for rel, body in (("physics:body0", a), ("physics:body1", b)):
                Sdf.RelationshipSpec(joint, rel, False).targetPathList.explicitItems = [joints.shard_paths[body]]
            Sdf.AttributeSpec(joint, "physics:breakForce", T.Float).default = float(f)
            Sdf.AttributeSpec(joint, "physics:breakTorque", T.Float).default = float(t)
            Sdf.AttributeSpec(joint, "physics:excludeFromArticulation", T.Bool, Sdf.VariabilityUniform).default = True
            for pos in ("physics:localPos0", "physics:localPos1"):
                Sdf.AttributeSpec(joint, pos, T.Point3f).default = Gf.Vec3f(*map(float, c))
    layer.Export(str(path))


@pytest.mark.parametrize("variant_set", [None, "pattern"])
def test_joints_layer_is_the_layer_sdf_writes(tmp_path, variant_set):
    from usdfracture.usd.bondlayer import Joints, write_joints_layer

    rng = np.random.default_rng(4)
    blocks = []
    for k, (n, m) in enumerate([(30, 70), (12, 20)] if variant_set else [(30, 70)]):
        shards = [f"/World/X_fractured/Shard_{i:04d}" for i in range(n)]
        pairs = np.sort(rng.integers(0, n, (m, 2)), axis=1)
        blocks.append(Joints(shards, pairs, rng.normal(size=(m, 3)), rng.random(m) * 1e3, rng.random(m),
                             variant=f"seed{k}" if variant_set else None))
    meta = {"defaultPrim": "World", **META}
    ours, theirs = tmp_path / "ours.usdc", tmp_path / "theirs.usdc"
    write_joints_layer(str(ours), meta, "/World/X_fractured", blocks, variant_set)
    _sdf_joints_layer(theirs, meta, "/World/X_fractured", blocks, variant_set)
    assert _text(ours) == _text(theirs)
