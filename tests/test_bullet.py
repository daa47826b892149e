"""The PyBullet loader against answers nobody here computed: analytic motion of hand-authored stages."""
import math
import warnings

import numpy as np
import pytest

pb = pytest.importorskip("pybullet")

from physics_stages import bind, body, ground, material, stage  # noqa: E402
from usdfracture.bullet import LoaderWarning, load  # noqa: E402
from usdfracture.bullet.simulate import Settings, configure, run  # noqa: E402

G = 9.81


def simulate(path, seconds, **settings):
    scene = load(str(path))
    st = Settings(**settings)
    configure(scene, st)
    run(scene, seconds, st)
    return scene


@pytest.mark.parametrize("up, mpu", [("Z", 1.0), ("Y", 1.0), ("Z", 0.01)])
def test_free_fall(tmp_path, up, mpu):
    s = stage(tmp_path / "fall.usda", up=up, mpu=mpu)
    start = [0.0, 0.0, 0.0]
    axis = {"Y": 1, "Z": 2}[up]
    start[axis] = 10.0 / mpu
    body(s, "/World/Box", translate=start, size=0.2 / mpu)
    s.Save()
    scene = simulate(tmp_path / "fall.usda", 1.0)
    pos, _ = scene.prim_pose("/World/Box")
    fallen = (start[axis] - pos[axis]) * mpu
    # semi-implicit Euler at 240 Hz falls g t dt / 2 further than the exact g t^2 / 2
    assert fallen == pytest.approx(0.5 * G + 0.5 * G / 240, abs=1e-3)
    others = [i for i in range(3) if i != axis]
    assert np.allclose(pos[others], 0.0, atol=1e-9)
    assert scene.bodies["/World/Box"].mass == pytest.approx(1000 * 0.2**3, rel=1e-6)


def _slope_and_box(path, theta, *, slope_material, box_material):
    """A 30-degree (theta) static slope and a 0.2 m box resting on it, each with its material."""
    s = stage(path)
    slope = ground(s, rotate=(theta, 0, 0))
    bind(slope, material(s, "/World/Looks/Slope", **slope_material))
    sn, c = math.sin(math.radians(theta)), math.cos(math.radians(theta))
    normal = np.array([0, -sn, c])  # the box sits on the slope: its centre half a side along the normal
    box = body(s, "/World/Box", translate=tuple(normal * 0.1), rotate=(theta, 0, 0), size=0.2)
    bind(box, material(s, "/World/Looks/Box", **box_material))
    s.Save()
    return normal * 0.1, np.array([0, -c, -sn])


@pytest.mark.parametrize("combine", [None, "min", "max"])
def test_incline_slides_with_the_materials_friction(tmp_path, combine):
    """Box and slope both of friction 0.3 (PhysX combines them to 0.3 whatever the mode; PyBullet
    alone would multiply them to 0.09): the box slides at g (sin - 0.3 cos)."""
    theta, mu = 30.0, 0.3
    start, down = _slope_and_box(tmp_path / "incline.usda", theta, slope_material=dict(friction=mu, combine=combine),
                                 box_material=dict(friction=mu, combine=combine))
    seconds = 1.0
    scene = simulate(tmp_path / "incline.usda", seconds, iterations=100)
    travelled = float(np.dot(scene.prim_pose("/World/Box")[0] - start, down))
    acceleration = 2 * travelled / seconds**2
    expected = G * (math.sin(math.radians(theta)) - mu * math.cos(math.radians(theta)))
    assert acceleration == pytest.approx(expected, rel=0.05)


def test_multiply_materials_combine_as_the_product(tmp_path):
    theta = 30.0
    start, down = _slope_and_box(tmp_path / "m.usda", theta, slope_material=dict(friction=0.8, combine="multiply"),
                                 box_material=dict(friction=0.5, combine="multiply"))
    scene = simulate(tmp_path / "m.usda", 1.0, iterations=100)
    acceleration = 2 * float(np.dot(scene.prim_pose("/World/Box")[0] - start, down))
    expected = G * (math.sin(math.radians(theta)) - 0.4 * math.cos(math.radians(theta)))
    assert acceleration == pytest.approx(expected, rel=0.05)


def test_static_friction_holds_a_box_its_dynamic_friction_would_not(tmp_path):
    """Static 0.7 > tan 30 = 0.577 > dynamic 0.5: the box stays. Given a push, it slides at the
    dynamic value and stops only where the slope holds it again."""
    start, _ = _slope_and_box(tmp_path / "stick.usda", 30.0, slope_material=dict(friction=0.5, static=0.7),
                              box_material=dict(friction=0.5, static=0.7))
    scene = simulate(tmp_path / "stick.usda", 1.0, iterations=100)
    assert np.linalg.norm(scene.prim_pose("/World/Box")[0] - start) < 1e-3
    # the same box with dynamic = static = 0.5 slides
    start, _ = _slope_and_box(tmp_path / "slide.usda", 30.0, slope_material=dict(friction=0.5),
                              box_material=dict(friction=0.5))
    scene = simulate(tmp_path / "slide.usda", 1.0, iterations=100)
    assert np.linalg.norm(scene.prim_pose("/World/Box")[0] - start) > 0.05


def _slide(path, box_friction, ground_friction, box_mode, ground_mode, *, third=None):
    """Deceleration (m/s^2) of a 0.2 m box sliding at 4 m/s on a flat ground, each of its own
    material; third: (friction, mode) of a second box sliding beside it (a third material)."""
    s = stage(path)
    floor = ground(s)
    bind(floor, material(s, "/World/Looks/Ground", friction=ground_friction, combine=ground_mode))
    box = body(s, "/World/Box", translate=(0, 0, 0.1), size=0.2, velocity=(4.0, 0, 0))
    box_material = material(s, "/World/Looks/Box", friction=box_friction, combine=box_mode)
    bind(box, box_material)
    if third is not None:
        other = body(s, "/World/Other", translate=(0, 1.0, 0.1), size=0.2, velocity=(4.0, 0, 0))
        bind(other, material(s, "/World/Looks/Other", friction=third[0], combine=third[1]))
        # ... and a fourth body of the box's material resting on the other: box against other
        top = body(s, "/World/Top", translate=(0, 1.0, 0.3), size=0.2, velocity=(4.0, 0, 0))
        bind(top, box_material)
    s.Save()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LoaderWarning)
        scene = load(str(path))
    st = Settings(iterations=50)
    configure(scene, st)
    v0 = scene.base_velocity(scene.bodies["/World/Box"])[0][0]
    run(scene, 0.05, st)  # settle onto the ground at speed
    v1 = scene.base_velocity(scene.bodies["/World/Box"])[0][0]
    run(scene, 0.2, st)
    v2 = scene.base_velocity(scene.bodies["/World/Box"])[0][0]
    scene.disconnect()
    assert v0 > v1 > v2 > 0
    return (v1 - v2) / 0.2, [str(w.message) for w in caught if issubclass(w.category, LoaderWarning)]


@pytest.mark.parametrize("box_mode, ground_mode, combined", [
    (None, None, 0.5), ("min", None, 0.2), ("max", "average", 0.8), ("multiply", "multiply", 0.16),
    ("average", "min", 0.2), ("max", "min", 0.8)])
def test_a_mixed_pair_slides_with_physx_combination_in_every_mode(tmp_path, box_mode, ground_mode, combined):
    """Friction 0.2 sliding on 0.8: PhysX combines them by the mode of higher priority (average <
    min < multiply < max): 0.5, 0.2, 0.16 or 0.8, and the box decelerates at combined * g."""
    deceleration, warned = _slide(tmp_path / "slide.usda", 0.2, 0.8, box_mode, ground_mode)
    assert deceleration == pytest.approx(combined * G, rel=0.05)
    assert warned == []


def test_a_third_material_that_pyBullet_cannot_hold_warns_with_its_error(tmp_path):
    """Box 0.2 on a ground of 0.8 (average) and a second body of 0.9 (max) that both touch: four
    pairs (box-ground 0.5, box-other 0.9, other-ground 0.9, box-box 0.2) for three values: no
    product holds them all, and the loader says how far off it leaves them."""
    deceleration, warned = _slide(tmp_path / "three.usda", 0.2, 0.8, None, None, third=(0.9, "max"))
    assert len(warned) == 1 and "dynamic friction by up to" in warned[0]
    error = float(warned[0].split("dynamic friction by up to ")[1].split(" %")[0]) / 100
    assert error > 0.05
    assert deceleration == pytest.approx(0.5 * G, rel=error)


def _bounce_apex(heights, hz):
    heights = np.asarray(heights)
    impact = int(np.argmin(heights[: int(0.6 * hz)]))  # first contact near t = sqrt(2h/g) = 0.45 s
    return heights[impact:].max()


def test_restitution_bounce_height(tmp_path):
    """Ball and floor both of restitution 0.5, dropped 1 m: it bounces to e^2 h = 0.25 m (PyBullet
    alone would multiply them to 0.25 and bounce to 0.0625 m)."""
    e, h, r, hz = 0.5, 1.0, 0.05, 240
    s = stage(tmp_path / "bounce.usda")
    plane = ground(s)
    bind(plane, material(s, "/World/Looks/Floor", restitution=e))
    ball = body(s, "/World/Ball", "Sphere", translate=(0, 0, h + r), radius=r)
    bind(ball, material(s, "/World/Looks/Ball", restitution=e))
    s.Save()
    scene = load(str(tmp_path / "bounce.usda"))
    st = Settings(hz=hz)
    configure(scene, st)
    heights = []
    run(scene, 1.5, st, record=lambda _: heights.append(scene.prim_pose("/World/Ball")[0][2] - r))
    apex = _bounce_apex(heights, hz)
    # Bullet applies restitution when the contact is found, a step early: about 6% off e^2 h at 240 Hz
    assert apex == pytest.approx(e**2 * h, rel=0.1)
    # and what PyBullet does with the same ball built by hand, restitution sqrt(e) on both sides
    # (float32 USD values: 1e-5)
    c = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -G, physicsClientId=c)
    pb.setPhysicsEngineParameter(fixedTimeStep=1 / hz, numSolverIterations=50, physicsClientId=c)
    floor = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
    pb.changeDynamics(floor, -1, restitution=math.sqrt(e), physicsClientId=c)
    shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=r, physicsClientId=c)
    mass = 1000 * 4 / 3 * math.pi * r**3
    ref = pb.createMultiBody(mass, shape, basePosition=[0, 0, h + r], useMaximalCoordinates=True, physicsClientId=c)
    pb.changeDynamics(ref, -1, restitution=math.sqrt(e), linearDamping=0, angularDamping=0, physicsClientId=c)
    ref_heights = [h]
    for _ in range(int(1.5 * hz)):
        pb.stepSimulation(physicsClientId=c)
        ref_heights.append(pb.getBasePositionAndOrientation(ref, physicsClientId=c)[0][2] - r)
    pb.disconnect(c)
    assert apex == pytest.approx(_bounce_apex(ref_heights, hz), rel=1e-5)


def test_free_spin_conserves_angular_momentum_about_the_centre_of_mass(tmp_path):
    from pxr import Gf, UsdPhysics

    s = stage(tmp_path / "spin.usda")
    prim = body(s, "/World/Top", translate=(1, 2, 3), size=0.5, angular=(200.0, 50.0, 100.0))
    mass = UsdPhysics.MassAPI.Apply(prim)
    mass.CreateMassAttr(3.0)
    mass.CreateCenterOfMassAttr(Gf.Vec3f(0.1, -0.05, 0.02))
    mass.CreateDiagonalInertiaAttr(Gf.Vec3f(0.02, 0.05, 0.08))
    q = Gf.Rotation(Gf.Vec3d(1, 1, 0), 35).GetQuat()
    mass.CreatePrincipalAxesAttr(Gf.Quatf(q))
    s.Save()
    scene = load(str(tmp_path / "spin.usda"), gravity=(0, 0, 0))
    st = Settings(hz=1000)
    configure(scene, st)
    b = scene.bodies["/World/Top"]
    assert np.allclose(b.principal_moments, [0.02, 0.05, 0.08], rtol=1e-6)
    assert b.mass == pytest.approx(3.0)

    def momentum():
        pos, orn = pb.getBasePositionAndOrientation(b.body_id, physicsClientId=scene.client)
        _, w = pb.getBaseVelocity(b.body_id, physicsClientId=scene.client)
        r = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return np.asarray(pos), r @ (b.principal_moments * (r.T @ np.asarray(w)))

    com0, l0 = momentum()
    expected_com = np.array([1, 2, 3]) + np.array([0.1, -0.05, 0.02])
    assert np.allclose(com0, expected_com, atol=1e-6)
    run(scene, 2.0, st)
    com1, l1 = momentum()
    assert np.allclose(com1, com0, atol=1e-6)  # it spins about its centre of mass
    assert np.linalg.norm(l1 - l0) / np.linalg.norm(l0) < 1e-2


def test_warnings_name_what_cannot_be_modelled(tmp_path):
    from pxr import UsdPhysics

    s = stage(tmp_path / "joint.usda")
    a = body(s, "/World/A", translate=(0, 0, 1))
    b = body(s, "/World/B", translate=(0, 0, 2))
    joint = UsdPhysics.RevoluteJoint.Define(s, "/World/Hinge")  # only fixed joints are simulated
    joint.CreateBody0Rel().SetTargets([a.GetPath()])
    joint.CreateBody1Rel().SetTargets([b.GetPath()])
    s.Save()
    with pytest.warns(LoaderWarning, match="/World/Hinge"):
        load(str(tmp_path / "joint.usda"))


def test_disabled_bodies_and_colliders_are_skipped(tmp_path):
    from pxr import UsdPhysics

    s = stage(tmp_path / "off.usda")
    a = body(s, "/World/A", translate=(0, 0, 1))
    UsdPhysics.RigidBodyAPI(a).CreateRigidBodyEnabledAttr(False)
    body(s, "/World/B", translate=(0, 0, 3))
    s.Save()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load(str(tmp_path / "off.usda"))
    assert list(scene.bodies) == ["/World/B"]


def _capsule_and_cylinder_stage(path):
    from pxr import UsdGeom, UsdPhysics

    s = stage(path)
    for kind, z in (("Capsule", 1.0), ("Cylinder", 3.0)):
        geom = getattr(UsdGeom, kind).Define(s, f"/World/{kind}")
        geom.CreateRadiusAttr(0.2)
        geom.CreateHeightAttr(0.6)
        geom.CreateAxisAttr("X")
        geom.AddTranslateOp().Set((0, 0, z))
        UsdPhysics.RigidBodyAPI.Apply(geom.GetPrim())
        UsdPhysics.CollisionAPI.Apply(geom.GetPrim())
    s.Save()


def test_capsule_and_cylinder_mass_inertia_and_fall(tmp_path):
    _capsule_and_cylinder_stage(tmp_path / "round.usda")
    scene = load(str(tmp_path / "round.usda"))
    r, h, rho = 0.2, 0.6, 1000.0
    cyl = scene.bodies["/World/Cylinder"]
    v = math.pi * r**2 * h
    assert cyl.mass == pytest.approx(rho * v, rel=1e-5)
    across = rho * v * (3 * r**2 + h**2) / 12
    assert sorted(cyl.principal_moments) == pytest.approx(sorted([0.5 * rho * v * r**2, across, across]), rel=1e-5)
    cap = scene.bodies["/World/Capsule"]
    assert cap.mass == pytest.approx(rho * (v + 4 / 3 * math.pi * r**3), rel=1e-5)
    st = Settings()
    configure(scene, st)
    run(scene, 0.5, st)
    for path, z in (("/World/Capsule", 1.0), ("/World/Cylinder", 3.0)):
        pos, _ = scene.prim_pose(path)
        assert z - pos[2] == pytest.approx(0.5 * G * 0.25 + 0.5 * G * 0.5 / 240, abs=1e-3)


@pytest.mark.parametrize("where, expected", [("default", 1000.0), ("material", 500.0), ("body", 2000.0)])
def test_mass_precedence(tmp_path, where, expected):
    from pxr import UsdPhysics

    s = stage(tmp_path / "m.usda")
    box = body(s, "/World/Box", translate=(0, 0, 1), size=0.5)
    if where in ("material", "body"):
        mat = material(s, "/World/Looks/Light")
        UsdPhysics.MaterialAPI(mat.GetPrim()).CreateDensityAttr(500.0)
        bind(box, mat)
    if where == "body":
        UsdPhysics.MassAPI.Apply(box).CreateDensityAttr(2000.0)  # the body's density beats the material's
    s.Save()
    scene = load(str(tmp_path / "m.usda"))
    assert scene.bodies["/World/Box"].mass == pytest.approx(expected * 0.125, rel=1e-6)


def test_initial_velocity_and_centimetre_units(tmp_path):
    s = stage(tmp_path / "v.usda", mpu=0.01)
    body(s, "/World/Box", translate=(0, 0, 1000), size=10, velocity=(300.0, 0, 0))  # 3 m/s
    s.Save()
    scene = load(str(tmp_path / "v.usda"), gravity=(0, 0, 0))
    st = Settings()
    configure(scene, st)
    run(scene, 1.0, st)
    pos, _ = scene.prim_pose("/World/Box")
    assert pos[0] == pytest.approx(300.0, rel=1e-6)  # stage units: 3 m in a second
    assert scene.bodies["/World/Box"].mass == pytest.approx(1000 * 0.1**3, rel=1e-5)


def test_fast_projectile_does_not_tunnel_through_a_thin_plate(tmp_path):
    from pxr import UsdGeom, UsdPhysics

    from usdfracture.bullet.simulate import fire_projectile

    s = stage(tmp_path / "plate.usda")
    plate = UsdGeom.Cube.Define(s, "/World/Plate")  # static: a collider without a body
    plate.CreateSizeAttr(1.0)
    plate.AddTranslateOp().Set((0, 0, 1))
    plate.AddScaleOp().Set((1, 1, 0.01))  # 1 cm thick
    UsdPhysics.CollisionAPI.Apply(plate.GetPrim())
    body(s, "/World/Marker", translate=(5, 5, 5), size=0.1)  # something dynamic to size the scene by
    s.Save()
    scene = load(str(tmp_path / "plate.usda"), gravity=(0, 0, 0))
    st = Settings()
    configure(scene, st)
    ball = fire_projectile(scene, (0, 0, 1.0), (0, 0, -200.0), mass=1.0, radius=0.02)  # 0.83 m per step
    run(scene, 0.5, st)
    z = pb.getBasePositionAndOrientation(ball, physicsClientId=scene.client)[0][2]
    assert z > 1.0  # stopped on (and bounced off) the plate instead of passing through it


def test_a_thin_flake_does_not_tunnel_through_a_thin_plate(tmp_path):
    """A 5 mm flake at 20 m/s moves 83 mm a step: each one-hull body sweeps a sphere of half its
    depth (continuous collision detection), and without it the flake passes through."""
    from pxr import UsdGeom, UsdPhysics

    s = stage(tmp_path / "flake.usda")
    plate = UsdGeom.Cube.Define(s, "/World/Plate")
    plate.CreateSizeAttr(1.0)
    plate.AddTranslateOp().Set((0, 0, 1))
    plate.AddScaleOp().Set((1, 1, 0.01))  # 1 cm thick
    UsdPhysics.CollisionAPI.Apply(plate.GetPrim())
    flake = body(s, "/World/Flake", translate=(0, 0, 1.5), size=1.0, mass=0.1, velocity=(0, 0, -20))
    UsdGeom.Xformable(flake).AddScaleOp().Set((0.1, 0.1, 0.005))
    s.Save()
    heights = []
    for ccd in (True, False):
        scene = load(str(tmp_path / "flake.usda"), gravity=(0, 0, 0))
        configure(scene, Settings())
        b = scene.bodies["/World/Flake"]
        if not ccd:
            pb.changeDynamics(b.body_id, -1, ccdSweptSphereRadius=0, physicsClientId=scene.client)
        run(scene, 0.5, Settings())
        heights.append(scene.prim_pose("/World/Flake")[0][2])
    assert heights[0] > 1.0  # stopped on the plate
    assert heights[1] < 0.0  # without the sweep it went through
