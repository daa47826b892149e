"""The PhysX engine: break inference and the run layer (no PhysX needed), then stages run in PhysX
(skipped where ``usdfracture[physx]`` is not installed)."""
import importlib.util
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from usdfracture.geometry import rotations
from usdfracture.physx.joints import BreakWatch, JointFrames, openings

HAS_PHYSX = importlib.util.find_spec("ovphysx") is not None
EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "usdfracture", *args], capture_output=True, text=True, cwd=cwd)


def _frames():
    """Two bodies at the origin and at x = 1, one joint at x = 0.5 between them (frames identity)."""
    return JointFrames(("/J",), ("/A", "/B"), np.array([0]), np.array([1]), np.array([[0.5, 0, 0]]),
                       np.array([[-0.5, 0, 0]]), np.array([[1.0, 0, 0, 0]]), np.array([[1.0, 0, 0, 0]]))


def test_openings_measure_the_gap_and_the_turn_between_a_joints_frames():
    f = _frames()
    q = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0]])
    d, a = openings(f, np.array([[0, 0, 0], [1.0, 0, 0]]), q)
    assert d[0] == pytest.approx(0, abs=1e-12) and a[0] == pytest.approx(0, abs=1e-7)
    d, _ = openings(f, np.array([[0, 0, 0], [1.0, 0.003, 0]]), q)
    assert d[0] == pytest.approx(0.003)
    # body B turned 5 degrees about its own frame's origin: its anchor swings, and the frames turn 5 degrees
    turn = rotations.quaternion(np.array([[math.cos(math.radians(5)), -math.sin(math.radians(5)), 0],
                                          [math.sin(math.radians(5)), math.cos(math.radians(5)), 0], [0, 0, 1]]))
    d, a = openings(f, np.array([[0, 0, 0], [1.0, 0, 0]]), np.array([[1.0, 0, 0, 0], turn]))
    assert math.degrees(a[0]) == pytest.approx(5.0, rel=1e-6)
    assert d[0] == pytest.approx(2 * 0.5 * math.sin(math.radians(2.5)), rel=1e-6)


def test_a_break_is_counted_past_the_stated_gap_or_angle_and_stays_counted():
    w = BreakWatch(_frames(), size_m=1.0)  # 1 cm, 2 degrees
    q = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0]])
    assert w.update(np.array([[0, 0, 0], [1.009, 0, 0]]), q) == 0 and w.pieces() == 1
    assert w.largest_intact == pytest.approx(0.009)
    assert w.update(np.array([[0, 0, 0], [1.011, 0, 0]]), q) == 1 and w.pieces() == 2
    assert w.update(np.array([[0, 0, 0], [1.0, 0, 0]]), q) == 1  # lined up again: still broken
    w = BreakWatch(_frames(), size_m=1.0)
    half = math.radians(2.5) / 2
    assert w.update(np.array([[0, 0, 0], [1.0, 0, 0]]),
                    np.array([[1.0, 0, 0, 0], [math.cos(half), math.sin(half), 0, 0]])) == 1  # 2.5 degrees about x


def test_the_run_layer_sublayers_the_stage_and_carries_the_setup_in_stage_units(tmp_path):
    from pxr import Usd, UsdGeom, UsdPhysics

    from usdfracture.physx.setup import PROJECTILE, ROOT, Projectile, Setup, write_setup

    src = tmp_path / "cm.usda"
    stage = Usd.Stage.CreateNew(str(src))
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    UsdGeom.SetStageUpAxis(stage, "Y")
    UsdPhysics.SetStageKilogramsPerUnit(stage, 0.001)
    box = UsdGeom.Cube.Define(stage, "/World/Box")
    UsdPhysics.RigidBodyAPI.Apply(box.GetPrim())
    UsdPhysics.CollisionAPI.Apply(box.GetPrim())
    stage.Save()
    setup = Setup(ground=0.25, friction=0.4, velocities={"/World/Box": ((1.0, 0, 0), (0, 0, math.pi))},
                  projectile=Projectile((0, 1.0, 0), (0, -5.0, 0), mass=2.0, radius=0.1), position_iterations=32, velocity_iterations=4)
    out = write_setup(stage, str(src), setup, str(tmp_path / "run.usda"), ["/World/Box"])
    run = Usd.Stage.Open(out)
    assert UsdGeom.GetStageMetersPerUnit(run) == 0.01 and UsdGeom.GetStageUpAxis(run) == "Y"
    ground = run.GetPrimAtPath(ROOT + "/Ground")
    top = UsdGeom.BBoxCache(0, ["default"]).ComputeWorldBound(ground).ComputeAlignedRange().GetMax()[1]
    assert top == pytest.approx(25.0)  # 0.25 m in cm
    body = run.GetPrimAtPath("/World/Box")
    assert tuple(body.GetAttribute("physics:velocity").Get()) == pytest.approx((100.0, 0, 0))
    assert tuple(body.GetAttribute("physics:angularVelocity").Get()) == pytest.approx((0, 0, 180.0))
    assert body.GetAttribute("physxRigidBody:solverPositionIterationCount").Get() == 32
    assert body.GetAttribute("physxRigidBody:solverVelocityIterationCount").Get() == 4
    material = UsdPhysics.MaterialAPI(run.GetPrimAtPath(ROOT + "/Material"))
    assert material.GetStaticFrictionAttr().Get() == pytest.approx(0.4)
    assert body.GetRelationship("material:binding:physics").GetTargets()[0] == material.GetPrim().GetPath()
    scene = UsdPhysics.Scene(run.GetPrimAtPath(ROOT + "/PhysicsScene"))
    assert tuple(scene.GetGravityDirectionAttr().Get()) == (0, -1, 0)
    assert scene.GetGravityMagnitudeAttr().Get() == pytest.approx(981.0)
    shot = run.GetPrimAtPath(PROJECTILE)
    assert shot.GetAttribute("physics:mass").Get() == pytest.approx(2000.0)  # grams
    assert shot.GetAttribute("radius").Get() == pytest.approx(10.0)


def test_the_cli_refuses_pybullets_glue_model_with_physx(tmp_path):
    r = _cli("verify", str(tmp_path / "x.usdc"), "--engine", "physx", "--glue-model", "joints")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--glue-model is PyBullet's" in r.stderr


@pytest.mark.skipif(HAS_PHYSX, reason="checks the message where PhysX is not installed")
def test_without_physx_the_engine_asks_for_the_extra(tmp_path):
    r = _cli("verify", EXAMPLE, "--engine", "physx")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "usdfracture[physx]" in r.stderr


@pytest.fixture(scope="module")
def glued_cube(tmp_path_factory):
    pytest.importorskip("ovphysx")
    from usdfracture.build import build

    out = str(tmp_path_factory.mktemp("physx") / "cube12.usdc")
    build(EXAMPLE, 12, out=out, seed=0)  # a 1 m concrete cube, 2400 kg
    return out


def test_physx_holds_the_mass_and_joints_as_authored_and_a_glued_cube_stands(glued_cube):
    from usdfracture.physx.scene import PhysxScene
    from usdfracture.physx.setup import Setup
    from usdfracture.physx.verify import watch

    with PhysxScene(glued_cube, Setup(ground=0.0)) as run:
        assert run.joint_count() == len(run.frames) > 0
        assert run.mass.sum() == pytest.approx(2400.0, rel=1e-6)
        drift, finite, state = watch(run, 0.5, 0.005)
        assert finite and drift < 1e-3 and run.broken() == 0 and run.pieces() == 1
        # standing still: the energy is what it was, less what resting sheds
        g = np.array([0, 0, -9.81])
        assert abs(run.energy(state, g) - run.energy(run.start, g)) < 1.0


def test_physx_free_fall_matches_gravity(glued_cube):
    from usdfracture.physx.scene import PhysxScene
    from usdfracture.physx.setup import Setup

    with PhysxScene(glued_cube, Setup(gravity=(0.0, 0.0, -10.0))) as run:
        s = run.step(120)
        fall = (run.com0 - s.com(run.com_local))[:, 2]
        # semi-implicit Euler at 240 Hz: 0.5 g t^2 plus half a step's worth
        assert fall == pytest.approx(0.5 * 10.0 * 0.5 ** 2, rel=0.01)
        assert run.broken() == 0


def test_a_radial_hit_breaks_bonds_in_physx_and_the_pieces_follow_the_broken_count(glued_cube):
    from usdfracture.physx.scene import PhysxScene
    from usdfracture.physx.simulate import impact_setup

    probe = PhysxScene(glued_cube)
    setup = impact_setup(probe, 0.0, radial=dict(centre=probe.bounds.mean(axis=0), impulse=3000.0, radius=1.0))
    assert setup.velocities
    with PhysxScene(glued_cube, setup, stage=probe.stage) as run:
        run.step(48)
        assert run.broken() > 0 and run.pieces() > 1
        assert run.pieces() <= len(run.paths)


def test_verify_and_simulate_with_physx_on_the_command_line(glued_cube, tmp_path):
    import json

    out = tmp_path / "baked.usda"
    commands = [["verify", glued_cube, "--engine", "physx", "--json", "--seconds", "0.25"],
                ["simulate", glued_cube, "--engine", "physx", "-o", str(out), "--seconds", "0.25", "--impact",
                 "0.5,0,0.5", "--impact-velocity=-10,0,0", "--impact-mass", "50"]]
    runs = [subprocess.Popen([sys.executable, "-m", "usdfracture", *c], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True) for c in commands]  # independent: side by side
    (verified, verify_err), (_, simulate_err) = [run.communicate() for run in runs]
    assert runs[0].returncode == 0, verify_err
    report = json.loads(verified)  # nothing but the report on stdout (PhysX's banners silenced)
    names = {c["name"]: c for c in report["checks"]}
    assert names["bonds broken standing"]["value"] == 0 and names["total mass kg"]["ok"]
    assert runs[1].returncode == 0 and simulate_err == "", simulate_err
    from pxr import Usd

    baked = Usd.Stage.Open(str(out))
    ball = baked.GetPrimAtPath("/World/Projectile").GetAttribute("xformOp:translate")
    assert ball.GetNumTimeSamples() == 16  # 0.25 s at 60 fps, both ends
    xs = [ball.Get(f)[0] for f in range(16)]
    assert xs[0] == pytest.approx(0.5 + 0.1 + 0.1, abs=1e-6)  # clear of the +X face by one radius
    assert min(xs) < 0.5 + 0.1 + 0.01  # it reached the face (and came back off the 2.4 t cube)


def test_the_projectile_starts_where_it_clears_the_asset_and_bad_iterations_are_refused(tmp_path):
    from usdfracture.errors import InputError
    from usdfracture.physx.setup import Setup, write_setup
    from usdfracture.physx.simulate import exit_distance

    box = np.array([[-0.5, -0.5, 0.0], [0.5, 0.5, 1.0]])
    # from the middle of the +X face, backwards along +X: the face plus a radius, plus a radius of room
    assert exit_distance(np.array([0.5, 0, 0.5]), np.array([1.0, 0, 0]), box, 0.1) == pytest.approx(0.2)
    # from the centre along a diagonal in the XY plane: out through the nearer side
    d = np.array([1.0, 1.0, 0]) / math.sqrt(2)
    assert exit_distance(np.array([0, 0, 0.5]), d, box, 0.1) == pytest.approx(0.6 * math.sqrt(2) + 0.1)
    from pxr import Usd

    stage = Usd.Stage.CreateInMemory()
    for bad in (0, 256, 2.5):
        with pytest.raises(InputError, match="iterations"):
            write_setup(stage, str(tmp_path / "s.usda"), Setup(velocity_iterations=bad), str(tmp_path / f"r{bad}.usda"), [])


@pytest.mark.parametrize("noise", [0.0, 0.15], ids=["planar", "rough"])
def test_shards_that_collide_as_their_stored_hulls_float_still_in_physx(tmp_path, noise):
    """Glued shards of a non-convex source, some colliding as a stored convex decomposition (a rough
    shard's on its collider child): PhysX collides them as those hulls (the run layer makes each a
    guide Mesh and disables the mesh it came from), so in zero gravity nothing moves or breaks.
    Decomposing the meshes itself, PhysX flew them apart (5 m in 2 s at 60 shards)."""
    pytest.importorskip("ovphysx")
    from pxr import Usd
    from sources import l_block_mesh, mesh_stage

    from usdfracture.build import build
    from usdfracture.physx.scene import PhysxScene
    from usdfracture.physx.setup import Setup
    from usdfracture.physx.verify import watch

    out = str(tmp_path / "l.usdc")
    build(str(mesh_stage(tmp_path / "l.usda", l_block_mesh())), 40, seed=1, noise=noise, out=out)
    stage = Usd.Stage.Open(out)
    decomposed = [p for p in stage.Traverse() if p.HasAPI("UsdFractureHullsAPI")]
    assert decomposed, "the case needs shards that are not convex"
    with PhysxScene(out, Setup(gravity=(0.0, 0.0, 0.0))) as run:
        drift, finite, _ = watch(run, 1.0, 0.01)
        assert finite and drift < 1e-4 and run.broken() == 0 and run.pieces() == 1
