"""Glue: bonds from shared faces, fixed joints in the stage, and joints that break as UsdPhysics says."""
import warnings

import numpy as np
import pytest

import usdfracture as uf
from sources import cube_stage
from usdcheck import STAGECHECK, parsed_physics, stagecheck_available, validator_errors

G = 9.81


def test_bonds_are_the_shared_faces_of_the_fracture():
    fr = uf.fracture(uf.Box(), 40, seed=2)
    from usdfracture.bonds import find_bonds, shared_faces

    pairs, area, centroid, normal = shared_faces(fr)
    for (a, b), ar, c, n in zip(pairs, area, centroid, normal):
        s = fr.shards[a]
        faces = np.split(s.face_indices, np.cumsum(s.face_counts)[:-1])
        (k,) = np.flatnonzero(s.face_neighbors == b)
        p = s.points[faces[k]]
        # the shared polygon: area by the shoelace formula in its own plane, centroid inside it
        vec = 0.5 * np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
        assert np.linalg.norm(vec) == pytest.approx(ar, rel=1e-9)
        assert np.allclose(vec / np.linalg.norm(vec), n, atol=1e-9)
        assert abs(np.dot(c - p[0], n)) < 1e-12
        # outward for a, towards b's site
        assert np.dot(fr.sites[b] - fr.sites[a], n) > 0
    bonds = find_bonds(fr)
    assert len(bonds) + bonds.slivers == len(pairs)
    assert bonds.area.min() >= bonds.min_area or bonds.slivers == 0
    assert set(np.unique(bonds.pairs)) == set(range(len(fr)))  # every shard keeps at least one bond


def test_glued_stage_has_one_fixed_joint_per_bond_and_passes_the_validators(tmp_path):
    from pxr import Usd, UsdPhysics

    out = str(tmp_path / "glued.usda")
    summary = uf.build(str(cube_stage(tmp_path / "c.usda", size=2.0)), 30, out=out, strength=2e5)
    assert validator_errors(out) == []
    stage = Usd.Stage.Open(out)
    table = stage.GetPrimAtPath(summary["root"] + "/Bonds")
    assert table.HasAPI("FractureBondsAPI")
    pairs = np.array(table.GetAttribute("fracture:bonds:shards").Get())
    area = np.array(table.GetAttribute("fracture:bonds:area").Get())
    width = table.GetAttribute("fracture:bonds:width").Get()
    assert width > 0 and np.median(area) >= width**2  # the median of all shared faces, slivers included
    assert len(pairs) == summary["bonds"] > 30
    from usdfracture.bullet.parse import parse_stage

    joints = dict(parse_stage(stage)["FixedJoint"])
    assert len(joints) == len(pairs)
    for k, (a, b) in enumerate(pairs):
        d = joints[f"{summary['root']}/Bonds/Bond_{k:05d}"]
        assert str(d.body0).endswith(f"Shard_{a:04d}") and str(d.body1).endswith(f"Shard_{b:04d}")
        assert d.breakForce == pytest.approx(2e5 * area[k], rel=1e-6)  # m and kg: stage units are SI
        assert d.breakTorque == pytest.approx(2e5 * area[k] * width, rel=1e-6)
        assert d.excludeFromArticulation and not d.collisionEnabled
        assert np.allclose(d.localPose0Position, d.localPose1Position)
    prim = stage.GetPrimAtPath(f"{summary['root']}/Bonds/Bond_00000")
    assert UsdPhysics.FixedJoint(prim)
    bodies, _ = parsed_physics(out)
    assert len(bodies) == 30
    if stagecheck_available():
        import subprocess
        import sys

        res = subprocess.run([sys.executable, STAGECHECK, out, "--shards", "30"], capture_output=True, text=True)
        assert res.returncode == 0, res.stdout


def test_break_force_is_converted_to_stage_units(tmp_path):
    """The same asset in centimetres and grams: breakForce = F_N / (kilogramsPerUnit * metersPerUnit)."""
    from pxr import Usd

    from usdfracture.bullet.parse import parse_stage

    m = cube_stage(tmp_path / "m.usda", size=1.0)
    cm = cube_stage(tmp_path / "cm.usda", size=100.0, mpu=0.01, kpu=0.001)
    limits = []
    for src in (m, cm):
        out = str(src).replace(".usda", ".glued.usda")
        uf.build(str(src), 10, out=out, strength=1e5, seed=4)
        joints = parse_stage(Usd.Stage.Open(out))["FixedJoint"]
        limits.append((np.array([d.breakForce for _, d in joints]), np.array([d.breakTorque for _, d in joints])))
    (force_m, torque_m), (force_cm, torque_cm) = limits
    assert np.allclose(force_cm, force_m / (0.001 * 0.01), rtol=1e-5)
    assert np.allclose(torque_cm, torque_m / (0.001 * 0.01**2), rtol=1e-5)
    assert validator_errors(str(cm).replace(".usda", ".glued.usda")) == []


def test_no_glue_and_bad_strength(tmp_path):
    src = str(cube_stage(tmp_path / "c.usda"))
    summary = uf.build(src, 10, out=str(tmp_path / "loose.usda"), glue=False)
    assert summary["bonds"] == 0
    assert "Bonds" not in open(tmp_path / "loose.usda").read()
    with pytest.raises(uf.InputError, match="strength"):
        uf.build(src, 10, out=str(tmp_path / "bad.usda"), strength=-1.0)
    with pytest.raises(uf.InputError, match="--strength only applies"):
        uf.build(src, 10, out=str(tmp_path / "bad.usda"), glue=False, strength=1e5)
    assert not (tmp_path / "bad.usda").exists()


pb = pytest.importorskip("pybullet")


def _beam(path, *, mpu=1.0, break_force=np.inf, break_torque=np.inf):
    """A held box A (kinematic) and a 2 kg box B beside it, glued on their shared face: the joint
    carries B's weight, F = m g, and its moment about the face, m g * 0.05 m (sizes in metres)."""
    from pxr import Gf, UsdPhysics

    from physics_stages import body, stage

    s = stage(path, mpu=mpu)
    u = 1.0 / mpu
    a = body(s, "/World/A", translate=(0, 0, 1 * u), size=0.1 * u)
    UsdPhysics.RigidBodyAPI(a).CreateKinematicEnabledAttr(True)
    b = body(s, "/World/B", translate=(0.1 * u, 0, 1 * u), size=0.1 * u, mass=2.0)
    joint = UsdPhysics.FixedJoint.Define(s, "/World/Glue")
    joint.CreateBody0Rel().SetTargets([a.GetPath()])
    joint.CreateBody1Rel().SetTargets([b.GetPath()])
    joint.CreateLocalPos0Attr(Gf.Vec3f(0.05 * u, 0, 0))
    joint.CreateLocalPos1Attr(Gf.Vec3f(-0.05 * u, 0, 0))
    joint.CreateBreakForceAttr(float(break_force / mpu))  # kilogramsPerUnit = 1
    joint.CreateBreakTorqueAttr(float(break_torque / mpu**2))
    s.Save()
    return path


def _drop_of_b(path, seconds=1.0, model="cluster"):
    from usdfracture.bullet import load
    from usdfracture.bullet.simulate import Settings, configure, run

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the kinematic holder is simulated as static
        scene = load(str(path), glue=model)
    configure(scene, Settings(iterations=100))
    z0 = scene.prim_pose("/World/B")[0][2] * scene.meters_per_unit
    run(scene, seconds, Settings(iterations=100))
    z1 = scene.prim_pose("/World/B")[0][2] * scene.meters_per_unit
    return z0 - z1, scene.glue


@pytest.mark.parametrize("model", ["cluster", "joints"])
@pytest.mark.parametrize("mpu", [1.0, 0.01])
def test_beam_holds_below_its_break_force_and_breaks_above(tmp_path, mpu, model):
    weight = 2.0 * G  # 19.6 N, moment 0.98 N m
    sag, glue = _drop_of_b(_beam(tmp_path / "hold.usda", mpu=mpu, break_force=1.3 * weight), 1.0, model)
    assert sag < 1e-3 and glue.broken_log == []
    fell, glue = _drop_of_b(_beam(tmp_path / "break.usda", mpu=mpu, break_force=0.7 * weight), 1.0, model)
    assert fell > 0.4 and len(glue.broken_log) == 1
    assert glue.broken_log[0][0] == 1  # at the first step: the full weight comes on at once
    # torque: m g * 0.05 m = 0.98 N m
    sag, glue = _drop_of_b(_beam(tmp_path / "t_hold.usda", mpu=mpu, break_torque=1.3 * weight * 0.05), 1.0, model)
    assert sag < 1e-3 and glue.broken_log == []
    fell, glue = _drop_of_b(_beam(tmp_path / "t_break.usda", mpu=mpu, break_torque=0.7 * weight * 0.05), 1.0,
                            model)
    assert fell > 0.4 and len(glue.broken_log) == 1


@pytest.fixture(scope="module")
def small_glued_cube(tmp_path_factory):
    """A 0.2 m stone cube (2400 kg/m^3, friction 0.5) in 50 glued shards, default strength."""
    folder = tmp_path_factory.mktemp("glued")
    src = cube_stage(folder / "cube.usda", size=0.2, translate=(0, 0, 0.1))
    out = str(folder / "cube.glued.usda")
    uf.build(str(src), 50, out=out, density=2400, seed=0)
    return out


def _scene(path, *, ground_at=None, model="cluster"):
    from usdfracture.bullet import load
    from usdfracture.bullet.simulate import Settings, add_ground, configure, set_friction

    scene = load(path, glue=model)
    configure(scene, Settings(iterations=50))
    add_ground(scene, height=ground_at, restitution=0.0)
    set_friction(scene, 0.5)
    return scene


@pytest.mark.parametrize("model", ["cluster", "joints"])
def test_glued_cube_stands_without_breaking(small_glued_cube, model):
    from usdfracture.bullet.simulate import Settings, run

    scene = _scene(small_glued_cube, model=model)
    p0 = scene.com_positions()
    run(scene, 2.0, Settings(iterations=50))
    drift = np.linalg.norm(scene.com_positions() - p0, axis=1).max()
    assert drift < 1e-3 * 0.2  # under 1 mm per metre of size
    assert scene.glue.broken_log == [] and len(scene.glue.pieces()) == 1
    # the loose shards of the same cube do slide apart at friction 0.5
    loose = small_glued_cube.replace(".glued.", ".loose.")
    uf.build(small_glued_cube.replace(".glued.usda", ".usda"), 50, out=loose, density=2400, seed=0, glue=False)
    scene = _scene(loose)
    p0 = scene.com_positions()
    run(scene, 2.0, Settings(iterations=50))
    assert np.linalg.norm(scene.com_positions() - p0, axis=1).max() > 10 * drift


@pytest.mark.parametrize("model", ["cluster", "joints"])
def test_glued_cube_dropped_stays_in_one_piece(small_glued_cube, model):
    from usdfracture.bullet.simulate import Settings, run

    scene = _scene(small_glued_cube, ground_at=-0.2, model=model)  # 0.2 m below it
    run(scene, 1.5, Settings(iterations=50))
    assert len(scene.glue.pieces()) == 1
    assert min(scene.com_positions()[:, 2]) < 0.0  # it did land


def test_cluster_and_joint_models_agree_on_a_hard_landing(small_glued_cube):
    """Dropped 1 m onto rigid ground the cube breaks; the two models of its bonds (one compound
    body with a stress solve, one constraint per bond) break it into about as many pieces
    (measured 25 and 23)."""
    from usdfracture.bullet.simulate import Settings, run

    pieces = {}
    for model in ("cluster", "joints"):
        scene = _scene(small_glued_cube, ground_at=-1.0, model=model)
        run(scene, 1.5, Settings(iterations=50))
        pieces[model] = len(scene.glue.pieces())
    assert min(pieces.values()) > 10
    assert 0.7 < pieces["cluster"] / pieces["joints"] < 1.4, pieces


@pytest.mark.parametrize("model", ["cluster", "joints"])
def test_glued_cube_shatters_when_hit(small_glued_cube, model):
    from usdfracture.bullet.simulate import Settings, fire_projectile, run

    scene = _scene(small_glued_cube, model=model)
    fire_projectile(scene, [0, 0, 0.1], [-10, 0, 0], mass=5.0, radius=0.05)
    run(scene, 1.0, Settings(iterations=50))
    assert len(scene.glue.pieces()) >= 3
    assert len(scene.glue.broken_log) > 10


def _momentum(scene, extra=()):
    """Total linear momentum (3,) kg m/s of the dynamic bodies and of extra (body id, mass)."""
    p = sum(b.mass * scene.base_velocity(b)[0] for b in scene.dynamic)
    for body, mass in extra:
        p = p + mass * np.asarray(pb.getBaseVelocity(body, physicsClientId=scene.client)[0])
    return p


def test_a_cluster_hit_in_zero_gravity_conserves_momentum_and_energy(small_glued_cube):
    """The parts that break off take what the ball gives them: momentum is conserved through the
    split (the step is solved again after it), and no energy appears."""
    from usdfracture.bullet import load
    from usdfracture.bullet.simulate import Settings, configure, fire_projectile, run

    scene = load(small_glued_cube)
    configure(scene, Settings(iterations=50))
    pb.setGravity(0, 0, 0, physicsClientId=scene.client)
    ball = fire_projectile(scene, [0, 0, 0.1], [-10, 0, 0], mass=5.0, radius=0.05)
    p0 = _momentum(scene, [(ball, 5.0)])
    e0 = 0.5 * 5.0 * 100
    run(scene, 0.5, Settings(iterations=50))
    assert len(scene.glue.pieces()) >= 3
    np.testing.assert_allclose(_momentum(scene, [(ball, 5.0)]), p0, atol=0.01 * np.linalg.norm(p0))
    v_ball = np.asarray(pb.getBaseVelocity(ball, physicsClientId=scene.client)[0])
    energy = 0.5 * 5.0 * v_ball @ v_ball + sum(0.5 * b.mass * scene.base_velocity(b)[0] @ scene.base_velocity(b)[0]
                                              for b in scene.dynamic)
    assert energy <= 1.01 * e0


def test_impulses_on_a_cluster_load_its_bonds(small_glued_cube):
    """The same impulse per unit mass on every shard accelerates the piece and loads no bond; an
    outward burst breaks it."""
    from usdfracture.bullet import load
    from usdfracture.bullet.simulate import Settings, configure, radial_impulse

    scene = load(small_glued_cube)
    configure(scene, Settings())
    kick = np.array([0.0, 3.0, 0.0])  # m/s
    scene.apply_impulses([(b, b.mass * kick) for b in scene.dynamic])
    assert scene.glue.broken_log == [] and len(scene.glue.pieces()) == 1
    velocities = np.array([scene.base_velocity(b)[0] for b in scene.dynamic])
    np.testing.assert_allclose(velocities, np.broadcast_to(kick, velocities.shape), atol=1e-9)
    radial_impulse(scene, [0, 0, 0.1], 20.0, 0.3)
    assert len(scene.glue.pieces()) > 10


def test_cluster_shards_sit_where_the_loose_shards_do(small_glued_cube):
    from usdfracture.bullet import load

    glued, loose = load(small_glued_cube), load(small_glued_cube, glue="none")
    assert loose.glue is None and len(glued.glue.pieces()) == 1
    for path in glued.bodies:
        a, b = glued.prim_pose(path), loose.prim_pose(path)
        np.testing.assert_allclose(a[0], b[0], atol=1e-9)
        assert abs(abs(np.dot(a[1], b[1])) - 1) < 1e-9


def test_simulate_bakes_the_shatter_and_verify_reports_the_bonds(small_glued_cube, tmp_path):
    import json
    import subprocess
    import sys

    from pxr import Usd, UsdGeom

    baked = str(tmp_path / "baked.usda")
    args = [sys.executable, "-m", "usdfracture", "simulate", small_glued_cube, "-o", baked, "--seconds", "1",
            "--impact", "0,0,0.1", "--impact-velocity=-10,0,0", "--impact-mass", "5", "--impact-radius", "0.05",
            "--iterations", "50", "-q"]
    res = subprocess.run(args, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    again = str(tmp_path / "again.usda")  # the cluster model's splits are deterministic too
    subprocess.run([again if a == baked else a for a in args], check=True, capture_output=True)
    assert open(baked, "rb").read() == open(again, "rb").read()
    stage = Usd.Stage.Open(baked)
    shards = [p for p in stage.Traverse() if p.GetName().startswith("Shard_")]
    end = stage.GetEndTimeCode()
    moved = [np.linalg.norm(np.array(UsdGeom.Xformable(p).ComputeLocalToWorldTransform(Usd.TimeCode(end)))[3, :3]
                            - np.array(UsdGeom.Xformable(p).ComputeLocalToWorldTransform(Usd.TimeCode(0)))[3, :3])
             for p in shards]
    assert max(moved) - min(moved) > 0.05  # not one rigid piece pushed along: it came apart
    res = subprocess.run([sys.executable, "-m", "usdfracture", "verify", small_glued_cube, "--json"],
                         capture_output=True, text=True)
    report = json.loads(res.stdout)
    checks = {c["name"]: c for c in report["checks"]}
    assert res.returncode == 0 and report["ok"], res.stdout
    assert checks["bonds"]["value"] > 100 and checks["bonds broken standing"]["value"] == 0


def test_glue_models_are_checked_and_round_colliders_fall_back_to_joints(tmp_path):
    from pxr import UsdPhysics

    from physics_stages import body, stage
    from usdfracture.bullet import LoaderWarning, load
    from usdfracture.bullet.joints import Glue

    s = stage(tmp_path / "balls.usda")
    a = body(s, "/World/A", "Sphere", translate=(0, 0, 1), radius=0.1)
    b = body(s, "/World/B", "Sphere", translate=(0.2, 0, 1), radius=0.1)
    joint = UsdPhysics.FixedJoint.Define(s, "/World/Glue")
    joint.CreateBody0Rel().SetTargets([a.GetPath()])
    joint.CreateBody1Rel().SetTargets([b.GetPath()])
    joint.CreateBreakForceAttr(100.0)
    s.Save()
    with pytest.raises(uf.InputError, match="glue model"):
        load(str(tmp_path / "balls.usda"), glue="springs")
    with pytest.warns(LoaderWarning, match="round colliders"):
        scene = load(str(tmp_path / "balls.usda"))
    assert isinstance(scene.glue, Glue) and len(scene.glue.joints) == 1
    assert load(str(tmp_path / "balls.usda"), glue="none").glue is None
