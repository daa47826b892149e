"""No silent wrong answers: stages made the way DCCs and pipelines make them (transforms, float32
meshes, animation, instancing, odd geometry, extreme sizes and positions), each against an
independent answer (closed form, trimesh, stagecheck), and every bad input refused in one line."""
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pxr import Gf

import usdfracture as uf
from sources import mesh_stage, new_stage
from usdcheck import assert_stage_ok

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "usdfracture", *args], capture_output=True, text=True, cwd=cwd)


def _world_shards(path):
    """[(world points (k, 3), counts, indices, mass)] of every shard of a built stage."""
    from pxr import Usd, UsdGeom, UsdPhysics

    stage = Usd.Stage.Open(str(path))
    out = []
    for prim in stage.Traverse():
        if prim.GetName().startswith("Shard_") and prim.IsA(UsdGeom.Mesh):
            m = UsdGeom.Mesh(prim)
            xf = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
            pts = np.asarray(m.GetPointsAttr().Get(), float) @ xf[:3, :3] + xf[3, :3]
            out.append((pts, np.asarray(m.GetFaceVertexCountsAttr().Get()), np.asarray(m.GetFaceVertexIndicesAttr().Get()),
                        UsdPhysics.MassAPI(prim).GetMassAttr().Get()))
    return out


def _trimesh_of(pts, counts, idx):
    tris, k = [], 0
    for c in counts:
        tris += [(idx[k], idx[k + i], idx[k + i + 1]) for i in range(1, c - 1)]
        k += c
    return trimesh.Trimesh(pts, np.array(tris), process=False)


def _cube_under(path, parent_matrix=None, prim_matrix=None):
    """A unit Cube under /World/Parent, each with an optional xformOp:transform (row-vector 4 x 4)."""
    from pxr import Gf, UsdGeom

    s = new_stage(path)
    parent = UsdGeom.Xform.Define(s, "/World/Parent")
    if parent_matrix is not None:
        parent.AddTransformOp().Set(Gf.Matrix4d(*np.asarray(parent_matrix, float).ravel().tolist()))
    cube = UsdGeom.Cube.Define(s, "/World/Parent/Cube")
    cube.CreateSizeAttr(1.0)
    if prim_matrix is not None:
        cube.AddTransformOp().Set(Gf.Matrix4d(*np.asarray(prim_matrix, float).ravel().tolist()))
    s.Save()
    return str(path)


def _affine(rng_values, translate):
    """A (4, 4) row-vector transform from 9 linear coefficients and a translation."""
    m = np.eye(4)
    m[:3, :3] = np.asarray(rng_values, float).reshape(3, 3)
    m[3, :3] = translate
    return m


def _rotation(a, b, c):
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", [a, b, c]).as_matrix()


linear = st.one_of(
    st.tuples(st.floats(0.2, 5.0), st.sampled_from([1.0, -1.0])).map(lambda s: np.eye(3) * s[0] * s[1]),  # uniform, mirrored
    st.tuples(st.floats(0.3, 3.0), st.floats(0.3, 3.0), st.floats(0.3, 3.0)).map(np.diag),  # non-uniform
    st.tuples(st.floats(-3.2, 3.2), st.floats(-1.5, 1.5), st.floats(-3.2, 3.2)).map(lambda a: _rotation(*a)),  # rotation
    st.floats(-0.8, 0.8).map(lambda k: np.array([[1.0, 0, 0], [k, 1.0, 0], [0, 0, 1.0]])),  # shear
)
offset = st.tuples(*[st.floats(-1e4, 1e4)] * 3)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(parent=linear, parent_at=offset, prim=linear, prim_at=st.tuples(*[st.floats(-2, 2)] * 3))
def test_any_transform_of_parent_and_source_gives_world_mass_volume_and_winding(tmp_path, parent, parent_at, prim,
                                                                                prim_at):
    """Mirror, uniform and non-uniform scale, rotation, shear and translation up to 1e4 m on the
    parent and on the source: the shards' world volume is |det| of the whole transform, the masses
    are that volume times the density, every shard is closed and outward in the world, and its
    mass properties match trimesh's on its world points."""
    p, q = _affine(parent, parent_at), _affine(prim, prim_at)
    src = _cube_under(tmp_path / "t.usda", p, q)
    out = tmp_path / "t.usdc"
    summary = uf.build(src, 6, out=str(out), density=1000.0, seed=1)
    det = abs(np.linalg.det(q[:3, :3] @ p[:3, :3]))
    assert summary["mass"] == pytest.approx(1000.0 * det, rel=1e-6)
    total = 0.0
    for pts, counts, idx, mass in _world_shards(out):
        m = _trimesh_of(pts, counts, idx)
        assert m.is_watertight and m.volume > 0  # outward in the world
        total += m.volume
        assert mass == pytest.approx(1000.0 * m.volume, rel=1e-5, abs=1e-9 * det)
    assert total == pytest.approx(det, rel=1e-6)
    assert_stage_ok(str(out), 6)


def test_a_scaled_parent_scales_the_mass_continuously(tmp_path):
    """Scale 2: 8000 kg (1000 before the fix, while the loader read 8000); scale (2, 2, 2.001):
    8004 kg, not an 8x jump; rotated and scaled, the inertia and break forces follow."""
    masses = []
    for s in ((2, 2, 2), (2, 2, 2.001)):
        src = _cube_under(tmp_path / f"s{s[2]}.usda", np.diag([*s, 1.0]))
        masses.append(uf.build(src, 10, out=str(tmp_path / f"s{s[2]}.usdc"), density=1000.0)["mass"])
    assert masses == pytest.approx([8000.0, 8004.0], rel=1e-6)
    rotated = np.eye(4)
    rotated[:3, :3] = _rotation(0.5, 0.7, 0.9) * 2.0
    src = _cube_under(tmp_path / "r.usda", rotated)
    out = str(tmp_path / "r.usdc")
    uf.build(src, 10, out=out, density=1000.0, strength=1e5)
    assert_stage_ok(out, 10)  # inertia against the world geometry
    from pxr import Usd

    stage = Usd.Stage.Open(out)
    table = stage.GetPrimAtPath("/World/Parent/Cube_fractured/Bonds")
    area = np.array(table.GetAttribute("usdfracture:bonds:area").Get())
    world = [m for m in _world_shards(out)]
    assert area.sum() > 0.5 * 4.0  # bonds of a 2 m cube: faces of metres squared, not a quarter of that
    assert len(world) == 10


@pytest.mark.parametrize("kind", ["box", "sphere480", "sphere2400"])
def test_convex_meshes_in_float32_cut_closed(tmp_path, kind):
    """Coplanar triangles of a float32 convex mesh are one plane: no near-duplicate clipping planes
    (they left 21 of 50 shards open on a 480-triangle sphere, volume error 0.4)."""
    from scipy.spatial.transform import Rotation

    if kind == "box":
        mesh = trimesh.creation.box(extents=[1.0, 2.0, 0.5])
        mesh.vertices = np.asarray(mesh.vertices) @ Rotation.from_euler("xyz", [0.3, 0.5, 0.7]).as_matrix().T
    else:
        count = {"sphere480": [11, 24], "sphere2400": [21, 60]}[kind]  # 2400: over 400 planes, two stages
        mesh = trimesh.creation.uv_sphere(radius=0.5, count=count)
    mesh.vertices = np.asarray(mesh.vertices, np.float32).astype(np.float64)
    src = mesh_stage(tmp_path / f"{kind}.usda", mesh)
    out = str(tmp_path / f"{kind}.usdc")
    uf.build(str(src), 50, out=out)
    assert_stage_ok(out, 50, convex=False)
    vol = sum(_trimesh_of(p, c, i).volume for p, c, i, _ in _world_shards(out))
    assert vol == pytest.approx(mesh.volume, rel=1e-5)


def test_overlapping_and_nested_bodies_are_refused_and_repaired_to_their_union(tmp_path):
    a = trimesh.creation.box(extents=[2, 1, 1])
    b = trimesh.creation.box(extents=[1, 1, 2])
    both = trimesh.util.concatenate([a, b])  # volume 4 by the integral, 3 as a solid
    src = mesh_stage(tmp_path / "both.usda", both)
    with pytest.raises(uf.InputError, match=r"bodies of the mesh cross each other .* first near \[.*--repair replaces"):
        uf.build(str(src), 10, out=str(tmp_path / "o.usdc"))
    summary = uf.build(str(src), 10, out=str(tmp_path / "o.usdc"), repair=True)
    assert summary["volume"] == pytest.approx(3.0, rel=1e-9)
    assert any("union" in r for r in summary["repairs"])
    outer, inner = trimesh.creation.box(extents=[2, 2, 2]), trimesh.creation.box(extents=[0.5, 0.5, 0.5])
    with pytest.raises(uf.InputError, match="inside another of the same orientation"):
        uf.build(str(mesh_stage(tmp_path / "nested.usda", trimesh.util.concatenate([outer, inner]))), 10,
                 out=str(tmp_path / "n.usdc"))
    inner.invert()  # a cavity: wound the other way, it is a hollow box, and fine
    summary = uf.build(str(mesh_stage(tmp_path / "hollow.usda", trimesh.util.concatenate([outer, inner]))), 10,
                       out=str(tmp_path / "h.usdc"))
    assert summary["volume"] == pytest.approx(8.0 - 0.125, rel=1e-9)
    assert not (tmp_path / "n.usdc").exists()


@pytest.mark.parametrize("offset", [(0.5, 0.3, 0.2), (0.3, 0.2, 0.5), (-0.25, 0.5, 0.25), (0.1, 0.1, 0.1)])
@pytest.mark.parametrize("kind", ["usda", "obj"])
def test_two_crossing_unit_boxes_are_refused_or_repaired_to_their_union(tmp_path, offset, kind):
    """A unit box and its copy moved by (a, b, c), |a| + |b| + |c| = 1, have a hull of volume
    1 + 1 = 2, what their doubled volume integral gives: that coincidence must not pass them as a
    convex solid. Refused; with --repair, the union: 2 - (1 - a)(1 - b)(1 - c) (1.72 for the first)."""
    a, b = trimesh.creation.box((1, 1, 1)), trimesh.creation.box((1, 1, 1))
    b.apply_translation(offset)
    both = trimesh.util.concatenate([a, b])
    if kind == "obj":
        src = str(tmp_path / "boxes.obj")
        both.export(src)
    else:
        src = str(mesh_stage(tmp_path / "boxes.usda", both))
    with pytest.raises(uf.InputError, match="bodies of the mesh cross each other") as refused:
        uf.build(src, 8, out=str(tmp_path / "o.usdc"))
    assert str(refused.value).count(os.path.basename(src)) == 1  # the path once
    union = 2.0 - float(np.prod(1.0 - np.abs(offset)))
    summary = uf.build(src, 8, out=str(tmp_path / "o.usdc"), repair=True)
    assert summary["volume"] == pytest.approx(union, rel=1e-6)  # the boxes are float32 in a USD Mesh
    assert summary["source_volume"] == pytest.approx(union, rel=1e-6)
    assert_stage_ok(str(tmp_path / "o.usdc"), 8, convex=False)


def test_a_real_mesh_whose_surface_crosses_itself_is_refused_without_a_false_promise(tmp_path):
    """pybullet_data's duck.obj: one body with two pairs of crossing triangles. Refused, naming the
    file once, and the error does not say --repair fixes it (with --repair it is refused the same)."""
    pybullet_data = pytest.importorskip("pybullet_data")
    duck = os.path.join(pybullet_data.getDataPath(), "duck.obj")
    for repair in (False, True):
        with pytest.raises(uf.InputError, match=r"the surface crosses itself \(2 pairs .*2 within one body") as e:
            uf.build(duck, 5, out=str(tmp_path / "d.usdc"), repair=repair)
        message = str(e.value)
        assert message.count("duck.obj") == 1 and "--repair does not untangle" in message
        assert "--repair replaces" not in message and "may fix" not in message


def test_concave_polygons_of_a_source_mesh_are_triangulated_right(tmp_path):
    """An L-prism whose two caps are concave hexagons: volume 3 (a fan from the reflex corner gave 3.035)."""
    from pxr import UsdGeom

    s = new_stage(tmp_path / "l.usda")
    ring = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]  # counter-clockwise, reflex at (1, 1)
    pts = [(x, y, 0.0) for x, y in ring] + [(x, y, 1.0) for x, y in ring]
    counts = [6, 6] + [4] * 6
    idx = list(reversed(range(6))) + list(range(6, 12))
    for k in range(6):
        j = (k + 1) % 6
        idx += [k, j, 6 + j, 6 + k]
    m = UsdGeom.Mesh.Define(s, "/World/L")
    m.CreatePointsAttr(pts)
    m.CreateFaceVertexCountsAttr(counts)
    m.CreateFaceVertexIndicesAttr(idx)
    m.CreateSubdivisionSchemeAttr("none")
    s.Save()
    for n in (10, 20):
        out = str(tmp_path / f"l{n}.usdc")
        assert uf.build(str(tmp_path / "l.usda"), n, out=out)["volume"] == pytest.approx(3.0, rel=1e-9)
        assert_stage_ok(out, n, convex=False)


def test_an_animated_source_is_read_at_the_start_time_or_the_one_asked(tmp_path):
    from pxr import Gf, UsdGeom

    s = new_stage(tmp_path / "anim.usda")
    s.SetStartTimeCode(1)
    s.SetEndTimeCode(10)
    cube = UsdGeom.Cube.Define(s, "/World/Cube")
    op = cube.AddTranslateOp()
    op.Set(Gf.Vec3d(5, 0, 0), 1)
    op.Set(Gf.Vec3d(10, 0, 0), 10)
    s.Save()

    def centre(out):
        pts = np.vstack([p for p, _, _, _ in _world_shards(out)])
        return (pts.min(0) + pts.max(0)) / 2

    uf.build(str(tmp_path / "anim.usda"), 8, out=str(tmp_path / "a.usdc"))
    np.testing.assert_allclose(centre(tmp_path / "a.usdc"), [5, 0, 0], atol=1e-6)
    uf.build(str(tmp_path / "anim.usda"), 8, out=str(tmp_path / "b.usdc"), time=10)
    from pxr import Usd

    stage = Usd.Stage.Open(str(tmp_path / "b.usdc"))
    assert stage.GetPrimAtPath("/World/Cube_fractured").GetAttribute("usdfracture:timeCode").Get() == 10
    # the shards sit where the source was at that time (the root is not animated: read at default)
    pts = np.vstack([p for p, _, _, _ in _world_shards(tmp_path / "b.usdc")])
    np.testing.assert_allclose((pts.min(0) + pts.max(0)) / 2, [10, 0, 0], atol=1e-6)


def test_sources_that_cannot_take_shards_next_to_them_are_refused(tmp_path):
    from pxr import UsdGeom, UsdPhysics

    s = new_stage(tmp_path / "inst.usda")
    proto = UsdGeom.Xform.Define(s, "/World/Proto")
    UsdGeom.Cube.Define(s, "/World/Proto/Cube")
    ref = UsdGeom.Xform.Define(s, "/World/Instance")
    ref.GetPrim().GetReferences().AddInternalReference(proto.GetPath())
    ref.GetPrim().SetInstanceable(True)
    s.Save()
    with pytest.raises(uf.InputError, match="inside the instance /World/Instance"):
        uf.build(str(tmp_path / "inst.usda"), 5, out=str(tmp_path / "o.usdc"), prim="/World/Instance/Cube")
    s = new_stage(tmp_path / "body.usda")
    holder = UsdGeom.Xform.Define(s, "/World/Body")
    UsdPhysics.RigidBodyAPI.Apply(holder.GetPrim())
    UsdPhysics.MassAPI.Apply(holder.GetPrim()).CreateMassAttr(50.0)
    UsdGeom.Cube.Define(s, "/World/Body/Cube")
    s.Save()
    with pytest.raises(uf.InputError, match="/World/Body is a rigid body"):
        uf.build(str(tmp_path / "body.usda"), 5, out=str(tmp_path / "o.usdc"))
    s = new_stage(tmp_path / "vset.usda")
    UsdGeom.Cube.Define(s, "/World/Cube")
    s.GetPrimAtPath("/World").GetVariantSets().AddVariantSet("fracture").AddVariant("mine")
    s.Save()
    with pytest.raises(uf.InputError, match="already has a variant set named 'fracture'"):
        uf.build(str(tmp_path / "vset.usda"), 5, out=str(tmp_path / "o.usdc"))
    # a shard of a glued fracture: its old bonds would dangle
    glued = str(tmp_path / "glued.usda")
    uf.build(EXAMPLE, 5, out=glued)
    with pytest.raises(uf.InputError, match="shard of a glued fracture"):
        uf.build(glued, 5, out=str(tmp_path / "again.usdc"), prim="/World/Cube_fractured/Shard_0000")
    loose = str(tmp_path / "loose.usda")
    uf.build(EXAMPLE, 5, out=loose, glue=False)
    again = str(tmp_path / "again.usdc")
    summary = uf.build(loose, 4, out=again, prim="/World/Cube_fractured/Shard_0001", glue=False)
    assert summary["shards"] == 4
    assert not (tmp_path / "o.usdc").exists()


@pytest.mark.parametrize("far", [1e5, 1e6])
def test_far_from_the_origin_the_shards_keep_their_precision(tmp_path, far):
    """At 1e5 m per-shard volumes were off by 1.8 % and every shard non-convex in float32; at 1e6 m
    the sites 'coincided'. Stored about the solid's centre, they match the same fracture at the origin."""
    from pxr import Gf, UsdGeom

    volumes = []
    for at in (0.0, far):
        s = new_stage(tmp_path / f"c{at}.usda")
        cube = UsdGeom.Cube.Define(s, "/World/Cube")
        cube.CreateSizeAttr(1.0)
        cube.AddTranslateOp().Set(Gf.Vec3d(at, at, 0))
        s.Save()
        out = str(tmp_path / f"c{at}.usdc")
        uf.build(str(tmp_path / f"c{at}.usda"), 30, out=out, seed=4)
        volumes.append([_trimesh_of(p - [at, at, 0], c, i).volume for p, c, i, _ in _world_shards(out)])
    # the stored shards, checked where float64 world coordinates do not round a face's Newell normal
    # (stagecheck sums cross products of world points: at 1e6 m they lose 1e-4 of a face's normal)
    from pxr import Sdf

    probe = Sdf.Layer.CreateNew(str(tmp_path / "probe.usda"))
    probe.subLayerPaths.append(out)
    spec = Sdf.CreatePrimInLayer(probe, "/World/Cube_fractured")
    spec.specifier = Sdf.SpecifierOver
    Sdf.AttributeSpec(spec, "xformOp:translate", Sdf.ValueTypeNames.Double3).default = (0.0, 0.0, 0.0)
    probe.defaultPrim = "World"
    built = Sdf.Layer.FindOrOpen(out)
    for key in ("upAxis", "metersPerUnit", "kilogramsPerUnit"):
        probe.pseudoRoot.SetInfo(key, built.pseudoRoot.GetInfo(key))
    probe.Save()
    assert_stage_ok(str(tmp_path / "probe.usda"), 30)
    np.testing.assert_allclose(volumes[1], volumes[0], rtol=1e-6)
    from usdfracture.bullet.verify import verify

    checks = {c["name"]: c for c in verify(out)["checks"]}
    assert checks["initial interpenetration m"]["ok"] and checks["standing drift m"]["ok"]


@pytest.mark.parametrize("args, words", [
    (["--seed", "-1"], "--seed must be at least 0"),
    (["--seed", str(2**31)], "--seed must be at most"),
    (["-n", str(10**9)], "-n must be at most"),
    (["-n", str(10**7)], "-n must be at most"),
    (["--resolution", "100000"], "--resolution must be at most"),
    (["--density", "1e-300"], "--density must be at least"),
    (["--density", "1e300"], "--density must be at most"),
    (["--strength", "1e300"], "--strength must be a positive number of pascals below"),
    (["--strength", "nan"], "--strength must be"),
    (["--min-volume", "1"], "--min-volume must be less than 1"),
])
def test_out_of_range_build_options_are_one_line_before_any_work(tmp_path, args, words):
    t0 = time.perf_counter()
    res = run("build", EXAMPLE, "-o", str(tmp_path / "o.usdc"), *args)
    assert res.returncode == 2 and words in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert time.perf_counter() - t0 < 30 and not (tmp_path / "o.usdc").exists()


def test_an_output_path_that_is_a_directory_is_refused(tmp_path):
    res = run("build", EXAMPLE, "-o", str(tmp_path))
    assert res.returncode == 2 and "is a directory" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize("kind, attrs", [("Sphere", {"radius": 0.001}), ("Sphere", {"radius": 0.003}),
                                         ("Capsule", {"radius": 0.0005, "height": 0.001}),
                                         ("Sphere", {"radius": 2000.0})])
def test_tiny_and_huge_primitives_are_closed_solids(tmp_path, kind, attrs):
    from sources import prim_stage

    src = prim_stage(tmp_path / f"{kind}.usda", kind, **attrs)
    out = str(tmp_path / "o.usdc")
    summary = uf.build(str(src), 10, out=out)
    r = attrs["radius"]
    exact = 4 / 3 * math.pi * r**3 + (math.pi * r * r * attrs.get("height", 0.0))
    assert summary["volume"] == pytest.approx(exact, rel=0.01)
    assert_stage_ok(out, 10)


def test_an_edge_of_four_faces_is_called_a_seam_not_a_hole(tmp_path):
    a = trimesh.creation.box(extents=[1, 1, 1])
    b = trimesh.creation.box(extents=[1, 1, 1])
    b.vertices = np.asarray(b.vertices) + [1.0, 1.0, 0.0]  # two cubes touching along one edge
    mesh = trimesh.util.concatenate([a, b])
    mesh.merge_vertices()
    with pytest.raises(uf.InputError, match="shared by more than two faces"):
        uf.build(str(mesh_stage(tmp_path / "seam.usda", mesh)), 5, out=str(tmp_path / "o.usdc"))


def test_flattened_and_packaged_outputs_are_the_same_bytes_every_run(tmp_path):
    for run in ("a", "b"):
        (tmp_path / run).mkdir()
        for ext in (".usdc", ".usdz"):
            uf.build(EXAMPLE, 8, out=str(tmp_path / run / f"x{ext}"), flatten=True)
        if run == "a":
            time.sleep(2.1)  # zip entries keep 2 s times: a clock in them would show
    for ext in (".usdc", ".usdz"):
        assert (tmp_path / "a" / f"x{ext}").read_bytes() == (tmp_path / "b" / f"x{ext}").read_bytes()


def _slow_save(tmp_path, n=6000):
    """A build long enough to be killed while saving; returns (process, output path)."""
    out = tmp_path / "big.usdc"
    # SIGINT as a terminal gives it: a shell starts background jobs (a CI script run with &) with it
    # ignored, and a Python started so keeps ignoring it
    proc = subprocess.Popen([sys.executable, "-m", "usdfracture", "build", EXAMPLE, "-n", str(n), "-o", str(out), "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while time.time() < deadline and not any(p.name.startswith(".usdfracture-") for p in tmp_path.iterdir()):
        time.sleep(0.01)
    return proc, out


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_terminated_build_leaves_nothing_behind(tmp_path, sig):
    proc, out = _slow_save(tmp_path)
    proc.send_signal(sig)
    proc.wait(60)
    assert proc.returncode in (130, 143), proc.stderr.read()
    assert [p.name for p in tmp_path.iterdir()] in ([], ["big.usdc"])  # done first, or nothing


def test_what_a_killed_build_leaves_the_next_one_removes(tmp_path):
    proc, out = _slow_save(tmp_path)
    proc.kill()
    proc.wait(60)
    left = [p.name for p in tmp_path.iterdir() if p.name.startswith(".usdfracture-")]
    uf.build(EXAMPLE, 5, out=str(tmp_path / "next.usdc"))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".usdfracture-")], left


def test_simulate_to_usdz_is_self_contained(tmp_path):
    stage = str(tmp_path / "c.usdc")
    uf.build(EXAMPLE, 10, out=stage)
    baked = tmp_path / "baked.usdz"
    res = run("simulate", stage, "-o", str(baked), "--seconds", "0.1", "-q")
    assert res.returncode == 0, res.stderr
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    os.replace(baked, elsewhere / "baked.usdz")
    os.remove(stage)
    from pxr import Usd

    s = Usd.Stage.Open(str(elsewhere / "baked.usdz"))
    assert len([p for p in s.Traverse() if p.GetName().startswith("Shard_")]) == 10


#: (arguments, words the one line on stderr says) of runs whose settings mean nothing: "{s}" is a
#: built stage, "{o}" an output that must not appear
MEANINGLESS = [
    (["verify", "{s}", "--seconds", "0"], "--seconds must be"),
    (["verify", "{s}", "--seconds", "-1"], "--seconds must be"),
    (["verify", "{s}", "--hz", "-240"], "--hz must be"),
    (["verify", "{s}", "--hz", "0"], "--hz must be"),
    (["verify", "{s}", "--hz", "nan"], "--hz must be"),
    (["simulate", "{s}", "-o", "{o}", "--seconds", "inf"], "--seconds must be"),
    (["simulate", "{s}", "-o", "{o}", "--impact", "0,0,0.5", "--impact-radius", "0"], "positive mass and radius"),
    (["simulate", "{s}", "-o", "{o}", "--impact", "0,0,0.5", "--impact-kind", "radial", "--impulse", "nan"],
     "finite centre and impulse"),
]


@pytest.fixture(scope="module")
def built_stage(tmp_path_factory) -> str:
    """One 5-shard stage the ``MEANINGLESS`` runs are given."""
    stage = str(tmp_path_factory.mktemp("meaningless") / "c.usdc")
    uf.build(EXAMPLE, 5, out=stage)
    return stage


@pytest.mark.parametrize("case", range(len(MEANINGLESS)), ids=[" ".join(a) for a, _ in MEANINGLESS])
def test_meaningless_runs_are_refused(built_stage, tmp_path, capsys, case):
    """Exit 2, one line on stderr, no output (the command line's ``main`` run in this process)."""
    from usdfracture.cli import main

    args, words = MEANINGLESS[case]
    out = tmp_path / "b.usda"
    try:
        code = main([a.format(s=built_stage, o=out) for a in args])
    except SystemExit as e:  # argparse's refusals
        code = e.code
    stderr = capsys.readouterr().err
    assert code == 2 and words in stderr and len(stderr.strip().splitlines()) == 1, stderr
    assert not out.exists()


def test_verify_fails_a_stage_with_shards_deleted(tmp_path):
    from pxr import Usd

    stage = str(tmp_path / "c.usda")
    uf.build(EXAMPLE, 12, out=stage, glue=False)
    s = Usd.Stage.Open(stage)
    for name in ("Shard_0003", "Shard_0010"):  # from whichever layer holds them (the shards' own)
        path = f"/World/Cube_fractured/{name}"
        for layer in s.GetLayerStack():
            with Usd.EditContext(s, layer):
                s.RemovePrim(path)
    s.Save()
    assert not s.GetPrimAtPath("/World/Cube_fractured/Shard_0003")
    res = run("verify", stage)
    assert res.returncode == 1
    assert "FAIL shards: 10" in res.stdout and "FAIL volume error" in res.stdout


def test_stages_simulate_and_verify_cannot_use_are_one_line(tmp_path):
    from pxr import Gf, Usd, UsdGeom

    plain = tmp_path / "plain.usda"
    s = new_stage(plain)
    UsdGeom.Cube.Define(s, "/World/Cube")
    s.Save()
    commands = [["simulate", str(plain), "-o", str(tmp_path / "b.usda")]]
    for what in ("inf mass", "nan translate"):
        stage = str(tmp_path / f"{what[:3]}.usda")
        uf.build(EXAMPLE, 5, out=stage, glue=False)
        st_ = Usd.Stage.Open(stage)
        prim = st_.GetPrimAtPath("/World/Cube_fractured/Shard_0002")
        if what == "inf mass":
            prim.GetAttribute("physics:mass").Set(float("inf"))
        else:
            UsdGeom.Xformable(prim).AddTranslateOp().Set(Gf.Vec3d(float("nan"), 0, 0))
        st_.Save()
        commands += [["verify", stage], ["simulate", stage, "-o", str(tmp_path / f"b{what[:3]}.usda")]]
    runs = [subprocess.Popen([sys.executable, "-m", "usdfracture", *c], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True) for c in commands]  # side by side: independent processes
    (_, err), *rest = [proc.communicate() for proc in runs]
    assert runs[0].returncode == 2 and "no dynamic rigid body" in err and not (tmp_path / "b.usda").exists()
    for proc, (_, err) in zip(runs[1:], rest):
        assert proc.returncode == 2 and "Shard_0002" in err and "not a finite number" in err, err
        assert len(err.strip().splitlines()) == 1
    assert not list(tmp_path.glob("b*.usda"))  # no simulate wrote a file


def test_a_missing_optional_package_is_one_line_saying_what_to_install(tmp_path):
    stage = str(tmp_path / "c.usdc")
    uf.build(EXAMPLE, 5, out=stage)
    code = ("import sys; sys.modules['pybullet'] = None; from usdfracture.cli import main; "
            f"sys.exit(main(['verify', {stage!r}]))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "needs pybullet" in res.stderr and "usdfracture[bullet]" in res.stderr


def test_a_clean_build_writes_nothing_on_stderr(tmp_path):
    res = run("build", EXAMPLE, "-n", "30", "-o", str(tmp_path / "o.usdc"), "--min-volume", "0.01",
              "--sites", "impact")
    assert res.returncode == 0 and res.stderr == "", res.stderr


def _held_cube(path, mesh=False):
    """A cube 100 units across under /World/ShardParent, which scales by 0.01, turns 90 degrees about z
    and moves: 1 m across in the world, and sites are given in the holder's frame."""
    from pxr import Gf, UsdGeom

    from sources import new_stage

    stage = new_stage(path)
    holder = UsdGeom.Xform.Define(stage, "/World/ShardParent")
    holder.AddTranslateOp().Set(Gf.Vec3d(5, -3, 2))
    holder.AddRotateZOp().Set(90.0)
    holder.AddScaleOp().Set(Gf.Vec3f(0.01, 0.01, 0.01))
    if mesh:
        box = trimesh.creation.box((100, 100, 100))
        m = UsdGeom.Mesh.Define(stage, "/World/ShardParent/Cube")
        m.CreatePointsAttr([Gf.Vec3f(*p) for p in box.vertices.tolist()])
        m.CreateFaceVertexCountsAttr([3] * len(box.faces))
        m.CreateFaceVertexIndicesAttr(box.faces.reshape(-1).tolist())
    else:
        UsdGeom.Cube.Define(stage, "/World/ShardParent/Cube").CreateSizeAttr(100.0)
    stage.Save()
    return str(path)


@pytest.mark.parametrize("mesh", [False, True], ids=["cube", "mesh"])
def test_site_errors_are_in_the_frame_the_sites_were_given_in(tmp_path, mesh):
    """Outside and too-close sites are reported with the coordinates and distances the user wrote
    (the holder's frame), and the limit in those units: 1e-9 of the solid's size, 1.73e-7 here."""
    src = _held_cube(tmp_path / "held.usda", mesh)
    sites = np.random.default_rng(0).uniform(-40, 40, (12, 3))
    uf.build(src, None, sites=sites, out=str(tmp_path / "ok.usdc"))
    far = sites.copy()
    far[3] = (60.0, 1.5, -2.25)
    with pytest.raises(uf.InputError, match=r"site 3 at \[60.0, 1.5, -2.25\] in the frame of /World/ShardParent"):
        uf.build(src, None, sites=far, out=str(tmp_path / "o.usdc"))
    near = sites.copy()
    near[7] = near[2] + (1e-7, 0, 0)  # 1e-9 m in the world: below the limit of 1.73e-9 m
    with pytest.raises(uf.InputError, match=r"sites 2 and 7 are 1e-07 apart in the frame of /World/ShardParent, "
                                            r"closer than 1.73e-07 \(1e-09 of the solid's size"):
        uf.build(src, None, sites=near, out=str(tmp_path / "o.usdc"))
    near[7] = near[2] + (2.5e-7, 0, 0)  # above the limit: cut apart
    assert uf.build(src, None, sites=near, out=str(tmp_path / "o.usdc"))["shards"] == 12
    same = sites.copy()
    same[9] = same[4]
    with pytest.raises(uf.InputError, match="sites 4 and 9 are the same point"):
        uf.build(src, None, sites=same, out=str(tmp_path / "o.usdc"))


@pytest.mark.parametrize("mass, density, scale, expected", [
    (50.0, 7000.0, 1.0, 50.0),    # both authored: the mass, as UsdPhysics has it
    (50.0, 7000.0, 2.0, 50.0),    # the body's mass whatever its transform
    (0.0, 7000.0, 2.0, 56000.0),  # mass 0 is "not set": the density times the world volume (8 m^3)
    (None, 300.0, 1.0, 300.0),
])
def test_authored_mass_takes_precedence_over_authored_density(tmp_path, mass, density, scale, expected):
    from pxr import Usd, UsdPhysics

    from sources import cube_stage

    src = cube_stage(tmp_path / "c.usda", scale=(scale, scale, scale))
    stage = Usd.Stage.Open(str(src))
    api = UsdPhysics.MassAPI.Apply(stage.GetPrimAtPath("/World/Cube"))
    if mass is not None:
        api.CreateMassAttr(mass)
    api.CreateDensityAttr(density)
    stage.Save()
    out = tmp_path / "o.usdc"
    summary = uf.build(str(src), 12, out=str(out))
    assert summary["mass"] == pytest.approx(expected, rel=1e-6)
    assert sum(m for *_, m in _world_shards(out)) == pytest.approx(expected, rel=1e-6)


def _damaged(src, out, name, damage):
    """``src`` with one body's mass properties changed by ``damage(MassAPI)`` in the root layer."""
    from pxr import Usd, UsdPhysics

    stage = Usd.Stage.Open(src)
    damage(UsdPhysics.MassAPI(stage.GetPrimAtPath(f"/World/Cube_fractured/{name}")))
    stage.GetRootLayer().Export(out)
    return out


@pytest.mark.parametrize("damage, failing", [
    (lambda m: m.GetMassAttr().Set(m.GetMassAttr().Get() * 10), "shard mass relative error"),
    (lambda m: m.GetMassAttr().Set(m.GetMassAttr().Get() * 1.001), "shard mass relative error"),
    (lambda m: m.GetCenterOfMassAttr().Set(m.GetCenterOfMassAttr().Get() + Gf.Vec3f(0.002, 0, 0)),
     "shard centre of mass error (of its limit)"),
    (lambda m: m.GetCenterOfMassAttr().Set(Gf.Vec3f(float("nan"), 0, 0)), "mass properties finite"),
    (lambda m: m.GetDiagonalInertiaAttr().Set(m.GetDiagonalInertiaAttr().Get() * 1.01), "shard inertia relative error"),
    (lambda m: m.GetPrincipalAxesAttr().Set(Gf.Quatf(0.9238795, 0.3826834, 0, 0) * m.GetPrincipalAxesAttr().Get()),
     "shard inertia relative error"),
    (lambda m: m.GetDiagonalInertiaAttr().Set(Gf.Vec3f(-1, 1, 1)), "mass properties finite"),
], ids=["mass-x10", "mass-0.1%", "com-2mm", "com-nan", "inertia-1%", "axes-45deg", "inertia-negative"])
def test_mass_checks_fail_one_damaged_shard(tmp_path, damage, failing):
    """Each body against its own mesh and the recorded density: one shard's damage fails exactly
    the check of that quantity, naming the shard; the undamaged asset passes them all."""
    from pxr import Usd

    from usdfracture.checks.masses import mass_property_checks

    src = str(tmp_path / "c.usdc")
    uf.build(EXAMPLE, 20, out=src, seed=3)
    assert all(c["ok"] for c in mass_property_checks(Usd.Stage.Open(src)))
    out = _damaged(src, str(tmp_path / "d.usda"), "Shard_0007", damage)
    checks = mass_property_checks(Usd.Stage.Open(out))
    assert [c["name"] for c in checks if not c["ok"]] == [failing]
    assert "Shard_0007" in next(c["note"] for c in checks if not c["ok"])


def test_verify_fails_a_shard_ten_times_too_heavy_and_a_nan_centre_of_mass(tmp_path):
    src = str(tmp_path / "c.usdc")
    uf.build(EXAMPLE, 6, out=src, seed=1)
    heavy = _damaged(src, str(tmp_path / "heavy.usda"), "Shard_0002",
                     lambda m: m.GetMassAttr().Set(m.GetMassAttr().Get() * 10))
    nan = _damaged(src, str(tmp_path / "nan.usda"), "Shard_0002",
                   lambda m: m.GetCenterOfMassAttr().Set(Gf.Vec3f(float("nan"), 0, 0)))
    cases = ((heavy, "FAIL shard mass relative error: 9 "), (nan, "FAIL mass properties finite: 1"))
    runs = [subprocess.Popen([sys.executable, "-m", "usdfracture", "verify", stage, "--seconds", "0.25"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for stage, _ in cases]
    for proc, (_, line) in zip(runs, cases):  # side by side: independent processes
        out, _ = proc.communicate()
        assert proc.returncode == 1 and line in out and out.rstrip().endswith("FAIL"), out


def test_crossing_bodies_that_share_a_vertex_are_still_two_bodies(tmp_path):
    """Two icospheres a radius apart whose surfaces meet at shared points: bodies are joined by
    edges, not points, so this is two crossing bodies (--repair's union), not one that crosses
    itself; the union is less than both and more than one."""
    a, b = trimesh.creation.icosphere(3, 1.0), trimesh.creation.icosphere(3, 1.0)
    b.apply_translation((1.0, 0, 0))
    src = str(mesh_stage(tmp_path / "spheres.usda", trimesh.util.concatenate([a, b])))
    with pytest.raises(uf.InputError, match="bodies of the mesh cross each other.*--repair replaces"):
        uf.build(src, 6, out=str(tmp_path / "o.usdc"))
    volume = uf.build(src, 6, out=str(tmp_path / "o.usdc"), repair=True)["volume"]
    assert a.volume < volume < 2 * a.volume - 1.0  # the lens of two unit spheres 1 apart is 5 pi / 12 = 1.31
