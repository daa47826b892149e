"""Momentum through splits: whatever breaks, the glue models hand on exactly the momentum they had.

Momentum is read from PyBullet's own bodies (mass, inertia and inertial frame from
``getDynamicsInfo``), not from the loader's bookkeeping, so a piece split with the wrong velocity shows.
"""
import numpy as np
import pytest

import usdfracture as uf
from sources import new_stage
from usdfracture.bullet.quiet import pybullet

pb = pybullet()


def body_motions(client):
    """(mass kg, principal moments (3,), inertial axes (3, 3) world, centre of mass (3,), v (3,), w (3,))
    of every dynamic PyBullet body, from PyBullet's own ``getDynamicsInfo``."""
    for k in range(pb.getNumBodies(physicsClientId=client)):
        body = pb.getBodyUniqueId(k, physicsClientId=client)
        mass, _, inertia, inertial_pos, inertial_orn = pb.getDynamicsInfo(body, -1, physicsClientId=client)[:5]
        if mass == 0:
            continue
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
        v, w = (np.asarray(x) for x in pb.getBaseVelocity(body, physicsClientId=client))
        base = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        axes = base @ np.array(pb.getMatrixFromQuaternion(inertial_orn)).reshape(3, 3)
        yield mass, np.asarray(inertia), axes, np.asarray(pos) + base @ np.asarray(inertial_pos), v, w


def world_momentum(client) -> tuple[np.ndarray, np.ndarray]:
    """(linear (3,) kg m/s, angular about the origin (3,) kg m^2/s) of every dynamic PyBullet body."""
    linear, angular = np.zeros(3), np.zeros(3)
    for mass, inertia, axes, com, v, w in body_motions(client):
        linear += mass * v
        angular += axes @ (inertia * (axes.T @ w)) + mass * np.cross(com, v)
    return linear, angular


def kinetic_energy(client) -> float:
    """Kinetic energy (J) of every dynamic PyBullet body."""
    total = 0.0
    for mass, inertia, axes, _, v, w in body_motions(client):
        local = axes.T @ w
        total += 0.5 * mass * float(v @ v) + 0.5 * float(inertia @ (local * local))
    return total


@pytest.fixture(scope="module")
def blocks(tmp_path_factory):
    """A 0.6 x 0.4 x 0.4 m stone block of 16 shards, glued at 1 Pa ... 1 MPa (six decades)."""
    from pxr import Gf, UsdGeom

    folder = tmp_path_factory.mktemp("momentum")
    src = folder / "block.usda"
    stage = new_stage(src)
    cube = UsdGeom.Cube.Define(stage, "/World/Block")
    cube.AddScaleOp().Set(Gf.Vec3f(0.3, 0.2, 0.2))
    stage.Save()
    out = {}
    for strength in (1.0, 1e2, 1e4, 1e6):
        out[strength] = str(folder / f"block_{strength:g}.usdc")
        uf.build(str(src), 16, out=out[strength], density=2400, seed=1, strength=strength)
    return out


def _zero_g(path, model):
    from usdfracture.bullet import load
    from usdfracture.bullet.simulate import Settings, configure

    scene = load(path, glue_model=model)
    configure(scene, Settings(iterations=50))
    pb.setGravity(0, 0, 0, physicsClientId=scene.client)
    return scene


@pytest.mark.parametrize("model", ["cluster", "joints"])
@pytest.mark.parametrize("strength", [1.0, 1e2, 1e4, 1e6])
def test_a_hit_keeps_the_linear_momentum_through_every_split(blocks, strength, model):
    """A 10 kg ball at 8 m/s into the block (no gravity, no ground): at any strength, from every bond
    breaking at once to none, the world's linear momentum is the ball's to 1e-9. (Angular momentum
    is not: PyBullet applies a contact's impulses at the two bodies' own contact points, a collision
    margin apart, and both glue models drift by 1e-3 of it in a step with or without a split.)"""
    from usdfracture.bullet.simulate import fire_projectile

    scene = _zero_g(blocks[strength], model)
    try:
        fire_projectile(scene, [0.0, 0.05, 0.03], [-8.0, 0.0, 0.0], mass=10.0, radius=0.08)
        p0, _ = world_momentum(scene.client)
        for _ in range(24):
            scene.step()
            p, _ = world_momentum(scene.client)
            np.testing.assert_allclose(p, p0, rtol=0, atol=1e-9 * np.linalg.norm(p0))
        if strength <= 1e2:
            assert len(scene.glue.pieces()) == 16  # every bond broke, most in steps that still overloaded
        if strength >= 1e6:
            assert len(scene.glue.pieces()) < 16
    finally:
        scene.disconnect()


@pytest.mark.parametrize("strength", [1.0, 1e4, 1e6])
def test_impulses_that_split_a_piece_change_its_momentum_by_exactly_the_impulses(blocks, strength):
    """Impulses split a cluster without a step in between: the world's linear momentum changes by
    their sum and its angular momentum by their moments, to 1e-9, however many bonds break."""
    scene = _zero_g(blocks[strength], "cluster")
    try:
        bodies = scene.dynamic
        pos, _ = scene.base_poses(bodies)
        rng = np.random.default_rng(0)
        impulses = rng.normal(size=(len(bodies), 3)) * np.array([b.mass for b in bodies])[:, None] * 3.0
        p0, l0 = world_momentum(scene.client)
        scene.apply_impulses(list(zip(bodies, impulses)))
        p1, l1 = world_momentum(scene.client)
        scale = np.linalg.norm(impulses, axis=1).sum()
        np.testing.assert_allclose(p1 - p0, impulses.sum(0), rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(l1 - l0, np.cross(pos, impulses).sum(0), rtol=0, atol=1e-9 * scale * 0.6)
        assert (len(scene.glue.pieces()) > 1) == (strength < 1e6)
    finally:
        scene.disconnect()
