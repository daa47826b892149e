"""Glue: bonds from shared faces, fixed joints in the stage, and joints that break as UsdPhysics says."""
import warnings

import numpy as np
import pytest

import usdfracture as uf
from sources import cube_stage
from usdcheck import parsed_physics, stagecheck, stagecheck_available, validator_errors

G = 9.81


def _polygon_section(p, n):
    """Area, centroid and second-moment tensor about the centroid of a planar polygon (k, 3) with
    unit normal n, by Green's theorem in its own plane (the classic shoelace-type formulas)."""
    u = np.cross(n, np.eye(3)[np.argmin(np.abs(n))])
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    x, y = p @ u, p @ w
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cr = x * y1 - x1 * y
    area = cr.sum() / 2
    cx, cy = ((x + x1) * cr).sum() / (6 * area), ((y + y1) * cr).sum() / (6 * area)
    ixx = ((y**2 + y * y1 + y1**2) * cr).sum() / 12 - area * cy**2  # integral of y^2
    iyy = ((x**2 + x * x1 + x1**2) * cr).sum() / 12 - area * cx**2  # integral of x^2
    ixy = ((x * y1 + 2 * x * y + 2 * x1 * y1 + x1 * y) * cr).sum() / 24 - area * cx * cy
    tensor = iyy * np.outer(u, u) + ixx * np.outer(w, w) + ixy * (np.outer(u, w) + np.outer(w, u))
    return area, cx * u + cy * w + (p[0] @ n) * n, tensor


def test_bonds_are_the_shared_faces_of_the_fracture():
    fr = uf.fracture(uf.Box(), 40, seed=2)
    from usdfracture.mechanics.bonds import find_bonds, shared_faces
    from usdfracture.mechanics.torsion import torsion_section

    faces = shared_faces(fr)
    for k, (a, b) in enumerate(faces["pairs"]):
        s = fr.shards[a]
        polys = np.split(s.face_indices, np.cumsum(s.face_counts)[:-1])
        (j,) = np.flatnonzero(s.face_neighbors == b)
        p = s.points[polys[j]]
        n = faces["normal"][k]
        area, centroid, tensor = _polygon_section(p, n)
        assert faces["area"][k] == pytest.approx(area, rel=1e-9)
        np.testing.assert_allclose(faces["centroid"][k], centroid, atol=1e-12)
        vec = 0.5 * np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
        assert np.allclose(vec / np.linalg.norm(vec), n, atol=1e-9)
        assert np.dot(fr.sites[b] - fr.sites[a], n) > 0  # outward for a, towards b's site
        # second moments about the principal axes, and the section moduli from the corners
        e1 = faces["axis"][k]
        e2 = np.cross(n, e1)
        i1, i2, torsion = faces["second_moments"][k]
        assert abs(e1 @ n) < 1e-12 and abs(e1 @ tensor @ e2) <= 1e-7 * np.abs(tensor).max()
        assert i1 == pytest.approx(e2 @ tensor @ e2, rel=1e-9) and i2 == pytest.approx(e1 @ tensor @ e1, rel=1e-9)
        # torsion from the face's own area and perimeter (a convex Voronoi face: one polygon)
        j_t, w_t = torsion_section(np.array([area]), np.array([np.linalg.norm(p - np.roll(p, -1, 0), axis=1).sum()]))
        assert torsion == pytest.approx(j_t[0], rel=1e-9) and torsion <= np.trace(tensor)
        r = p - centroid
        z1, z2, zt = faces["section_moduli"][k]
        assert z1 == pytest.approx(i1 / np.abs(r @ e2).max(), rel=1e-9)
        assert z2 == pytest.approx(i2 / np.abs(r @ e1).max(), rel=1e-9)
        assert zt == pytest.approx(w_t[0], rel=1e-9)
    bonds = find_bonds(fr)
    assert len(bonds) + bonds.slivers == len(faces["pairs"])
    assert bonds.slivers > 0 and bonds.area.min() >= bonds.min_area  # some faces are slivers, none bonded
    assert set(np.unique(bonds.pairs)) == set(range(len(fr)))  # every shard keeps at least one bond


def test_a_rectangular_bond_has_the_beam_section_of_a_rectangle():
    """Two shards of a 2 x 0.3 x 0.1 bar meet on a 0.3 x 0.1 rectangle: I = b h^3 / 12, Z = b h^2 / 6,
    and Saint-Venant's torsion of a 3:1 rectangle (Timoshenko & Goodier's table: J = 0.263 b h^3,
    T / tau_max = 0.267 b h^2)."""
    from usdfracture.mechanics.bonds import Strength, find_bonds
    from usdfracture.mechanics.stress import coulomb_friction

    fr = uf.fracture(uf.Box(size=(2.0, 0.3, 0.1)), sites=[[-0.5, 0, 0], [0.5, 0, 0]])
    bonds = find_bonds(fr)
    b, h = 0.3, 0.1
    assert bonds.area[0] == pytest.approx(b * h)
    assert abs(bonds.axis[0] @ [0, 1, 0]) == pytest.approx(1.0)  # the long side is e1
    np.testing.assert_allclose(bonds.second_moments[0], [b * h**3 / 12, h * b**3 / 12, 0.263 * b * h**3], rtol=2e-3)
    np.testing.assert_allclose(bonds.section_moduli[0], [b * h**2 / 6, h * b**2 / 6, 0.267 * b * h**2], rtol=2e-3)
    cap = bonds.capacities(Strength(1e6, 1e7, 2e6))[0]
    # a rectangle's extreme corner for a moment halfway between its axes: 1 / Zd = (1 / Z1 + 1 / Z2) / sqrt 2
    zd = np.sqrt(2) / (6 / (b * h**2) + 6 / (h * b**2))
    np.testing.assert_allclose(cap, [1e6 * b * h, 1e7 * b * h, 2e6 * b * h, 1e6 * b * h**2 / 6, 1e6 * h * b**2 / 6,
                                     2e6 * bonds.section_moduli[0][2], coulomb_friction(1e7, 2e6), 1e6 * zd, 1e6 * zd])
    force, torque = bonds.break_limits(Strength(1e6, 1e7, 2e6))
    assert force[0] == pytest.approx(1e6 * b * h) and torque[0] == pytest.approx(1e6 * b * h**2 / 6)


def test_glued_stage_has_one_fixed_joint_per_bond_and_passes_the_validators(tmp_path):
    from pxr import Usd, UsdPhysics

    out = str(tmp_path / "glued.usda")
    summary = uf.build(str(cube_stage(tmp_path / "c.usda", size=2.0)), 30, out=out, strength=2e5)
    assert validator_errors(out) == []
    stage = Usd.Stage.Open(out)
    table = stage.GetPrimAtPath(summary["root"] + "/Bonds")
    assert table.HasAPI("UsdFractureBondsAPI")
    get = lambda name: np.array(table.GetAttribute(f"usdfracture:bonds:{name}").Get())  # noqa: E731
    pairs, area, moduli = get("shards"), get("area"), get("sectionModuli")
    st, sc, ss = (table.GetAttribute(f"usdfracture:bonds:{k}Strength").Get() for k in ("tensile", "compressive", "shear"))
    assert (st, sc, ss) == (2e5, 2e6, 2e5)  # the default ratios
    bodies = [str(p) for p in table.GetRelationship("usdfracture:bonds:bodies").GetTargets()]
    assert len(bodies) == 30 and bodies[7].endswith("Shard_0007")
    assert len(pairs) == summary["bonds"] > 30
    from usdfracture.bullet.parse import parse_stage

    joints = dict(parse_stage(stage)["FixedJoint"])
    assert len(joints) == len(pairs)
    for k, (a, b) in enumerate(pairs):
        d = joints[f"{summary['root']}/Bonds/Bond_{k:05d}"]
        assert str(d.body0) == bodies[a] and str(d.body1) == bodies[b]
        assert d.breakForce == pytest.approx(2e5 * area[k], rel=1e-6)  # m and kg: stage units are SI
        assert d.breakTorque == pytest.approx(2e5 * moduli[k].min(), rel=1e-6)
        assert d.excludeFromArticulation and not d.collisionEnabled
        assert np.allclose(d.localPose0Position, d.localPose1Position)
    prim = stage.GetPrimAtPath(f"{summary['root']}/Bonds/Bond_00000")
    assert UsdPhysics.FixedJoint(prim)
    bodies, _ = parsed_physics(out)
    assert len(bodies) == 30
    if stagecheck_available():
        code, output = stagecheck(out, "--shards", "30")
        assert code == 0, output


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
    with pytest.raises(uf.InputError, match="--shear-strength"):
        uf.build(src, 10, out=str(tmp_path / "bad.usda"), shear_strength=float("nan"))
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
        scene = load(str(path), glue_model=model)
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
    """A 0.2 m stone cube (2400 kg/m^3, friction 0.5) in 50 shards glued at 3e5 Pa: weak enough for a
    5 kg ball at 10 m/s to break it."""
    folder = tmp_path_factory.mktemp("glued")
    src = cube_stage(folder / "cube.usda", size=0.2, translate=(0, 0, 0.1))
    out = str(folder / "cube.glued.usda")
    # Qhull's cells, which these trajectories were measured on: TetGen numbers the same cells apart, and
    # on its numbering the 10 m/s hit breaks nothing and the joints drift 0.22 mm (README, stability)
    uf.build(str(src), 50, out=out, density=2400, seed=0, strength=3e5, engine="qhull")
    return out


def _scene(path, *, ground_at=None, model="cluster"):
    from usdfracture.bullet import load
    from usdfracture.bullet.materials import Material
    from usdfracture.bullet.simulate import Settings, add_ground, configure, set_friction

    scene = load(path, glue_model=model)
    configure(scene, Settings(iterations=50))
    add_ground(scene, height=ground_at, material=Material(0.5, 0.5, 0.0))
    set_friction(scene, 0.5)
    return scene


@pytest.fixture(scope="module")
def loose_drift(small_glued_cube):
    """How far (m) the loose shards of the same cube slide in 2 s at friction 0.5."""
    from usdfracture.bullet.simulate import Settings, run

    loose = small_glued_cube.replace(".glued.", ".loose.")
    uf.build(small_glued_cube.replace(".glued.usda", ".usda"), 50, out=loose, density=2400, seed=0, glue=False,
             engine="qhull")
    scene = _scene(loose)
    p0 = scene.com_positions()
    run(scene, 2.0, Settings(iterations=50))
    return np.linalg.norm(scene.com_positions() - p0, axis=1).max()


@pytest.mark.parametrize("model", ["cluster", "joints"])
def test_glued_cube_stands_without_breaking(small_glued_cube, loose_drift, model):
    from usdfracture.bullet.simulate import Settings, run

    scene = _scene(small_glued_cube, model=model)
    p0 = scene.com_positions()
    run(scene, 2.0, Settings(iterations=50))
    drift = np.linalg.norm(scene.com_positions() - p0, axis=1).max()
    assert drift < 1e-3 * 0.2  # under 1 mm per metre of size
    assert scene.glue.broken_log == [] and len(scene.glue.pieces()) == 1
    assert loose_drift > 10 * drift  # the loose shards of the same cube do slide apart at friction 0.5


@pytest.mark.parametrize("model, strength", [("cluster", 3e5), ("joints", 2e6)])
def test_glued_cube_of_qhull_seed_0_dropped_stays_in_one_piece(small_glued_cube, model, strength):
    """Dropped 0.2 m onto the ground, the cube lands whole. The joints model reads its bonds' loads
    off PyBullet's constraint forces, which at landing peak at 7x the cluster model's (utilisation 1.86
    against 0.25 at 3e5 Pa, measured): it holds a 2 MPa copy of the cube."""
    from usdfracture.bullet.simulate import Settings, run

    path = small_glued_cube
    if strength != 3e5:
        path = small_glued_cube.replace(".glued.", f".glued{strength:g}.")
        uf.build(small_glued_cube.replace(".glued.usda", ".usda"), 50, out=path, density=2400, seed=0,
                 strength=strength, engine="qhull")
    scene = _scene(path, ground_at=-0.2, model=model)  # 0.2 m below it
    worst = []
    # it lands at 0.2 s, where the loads peak; by 0.6 s they are under 1 % of the bonds' capacity
    run(scene, 0.6, Settings(iterations=50), record=lambda i: worst.append(max(scene.glue.bond_utilisation().values(),
                                                                              default=0.0)))
    assert len(scene.glue.pieces()) == 1
    assert min(scene.com_positions()[:, 2]) < 0.0  # it did land
    assert 0.05 < max(worst) < 1.0  # it felt the landing


@pytest.mark.parametrize("model, pieces, bonds", [("cluster", 3, 10), ("joints", 2, 3)])
def test_glued_cube_of_qhull_seed_0_shatters_when_hit(small_glued_cube, model, pieces, bonds):
    """A 5 kg ball at 10 m/s breaks the 19 kg cube. Less as joints: the ball meets one 0.4 kg shard
    on soft constraints instead of the rigid piece, and the contact force is that much smaller."""
    from usdfracture.bullet.simulate import Settings, fire_projectile, run

    scene = _scene(small_glued_cube, model=model)
    fire_projectile(scene, [0, 0, 0.1], [-10, 0, 0], mass=5.0, radius=0.05)
    run(scene, 0.25, Settings(iterations=50))  # every bond that breaks in 1 s has broken by then
    assert len(scene.glue.pieces()) >= pieces
    assert len(scene.glue.broken_log) >= bonds, len(scene.glue.broken_log)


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

    glued, loose = load(small_glued_cube), load(small_glued_cube, glue_model="none")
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
    # a quarter second: the hit has split the cube (pieces 0.3 m apart; 0.45 m at 1 s)
    args = [sys.executable, "-m", "usdfracture", "simulate", small_glued_cube, "-o", baked, "--seconds", "0.25",
            "--impact", "0,0,0.1", "--impact-velocity=-10,0,0", "--impact-mass", "5", "--impact-radius", "0.05",
            "--iterations", "50", "-q"]
    again = str(tmp_path / "again.usda")  # the cluster model's splits are deterministic too
    verify = [sys.executable, "-m", "usdfracture", "verify", small_glued_cube, "--json"]
    runs = [subprocess.Popen(a, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for a in (args, [again if a == baked else a for a in args], verify)]  # independent: side by side
    (_, err), (_, err_again), (verified, _) = [run.communicate() for run in runs]
    assert runs[0].returncode == 0 and runs[1].returncode == 0, err + err_again
    assert open(baked, "rb").read() == open(again, "rb").read()
    stage = Usd.Stage.Open(baked)
    shards = [p for p in stage.Traverse() if p.GetName().startswith("Shard_")]
    end = stage.GetEndTimeCode()
    moved = [np.linalg.norm(np.array(UsdGeom.Xformable(p).ComputeLocalToWorldTransform(Usd.TimeCode(end)))[3, :3]
                            - np.array(UsdGeom.Xformable(p).ComputeLocalToWorldTransform(Usd.TimeCode(0)))[3, :3])
             for p in shards]
    assert max(moved) - min(moved) > 0.05  # not one rigid piece pushed along: it came apart
    report = json.loads(verified)
    checks = {c["name"]: c for c in report["checks"]}
    assert runs[2].returncode == 0 and report["ok"], verified
    assert checks["bonds"]["value"] > 100 and checks["bonds broken standing"]["value"] == 0


def test_glue_models_are_checked_and_round_colliders_fall_back_to_joints(tmp_path):
    from pxr import UsdPhysics

    from physics_stages import body, stage
    from usdfracture.bullet import LoaderWarning, load
    from usdfracture.bullet.joints import JointModel

    s = stage(tmp_path / "balls.usda")
    a = body(s, "/World/A", "Sphere", translate=(0, 0, 1), radius=0.1)
    b = body(s, "/World/B", "Sphere", translate=(0.2, 0, 1), radius=0.1)
    joint = UsdPhysics.FixedJoint.Define(s, "/World/Glue")
    joint.CreateBody0Rel().SetTargets([a.GetPath()])
    joint.CreateBody1Rel().SetTargets([b.GetPath()])
    joint.CreateBreakForceAttr(100.0)
    s.Save()
    with pytest.raises(uf.InputError, match="glue model"):
        load(str(tmp_path / "balls.usda"), glue_model="springs")
    with pytest.warns(LoaderWarning, match="round colliders"):
        scene = load(str(tmp_path / "balls.usda"))
    assert isinstance(scene.glue, JointModel) and len(scene.glue.joints) == 1
    assert load(str(tmp_path / "balls.usda"), glue_model="none").glue is None


def test_contacts_that_touch_no_watched_piece_are_none_of_its_loads(small_glued_cube):
    """Two bodies touching far from the asset: the world has contacts, but none on the intact
    piece, which then has no contact loads (this raised IndexError before)."""
    from usdfracture.bullet import load

    scene = load(small_glued_cube)
    pb.setGravity(0, 0, 0, physicsClientId=scene.client)
    shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.05, physicsClientId=scene.client)
    for z in (0.0, 0.09):  # overlapping by 1 cm, 5 m away
        pb.createMultiBody(1.0, shape, basePosition=[5.0, 0.0, z], physicsClientId=scene.client)
    pb.performCollisionDetection(physicsClientId=scene.client)
    assert pb.getContactPoints(physicsClientId=scene.client)
    assert any(p.solver is not None for p in scene.glue.intact)  # a piece whose loads are read
    pieces = len(scene.glue.intact)
    for _ in range(10):
        scene.glue.step()  # reads the world's contacts, none of them on the piece
    assert scene.glue.broken_log == [] and len(scene.glue.intact) == pieces
