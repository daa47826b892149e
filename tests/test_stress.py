"""Bond loads of an intact piece (usdfracture.stress) against statics worked by hand and an
independent dense least-squares solve."""
import numpy as np
import pytest

from usdfracture.stress import BondNetwork, StressSolver, equilibrium_matrix

G = 9.81


def _net(com, pairs, point, capacity, lever=0.1, fixed=()):
    com = np.asarray(com, float)
    pairs = np.asarray(pairs, int).reshape(-1, 2)
    fx = np.zeros(len(com), bool)
    fx[list(fixed)] = True
    return BondNetwork(com, pairs, np.asarray(point, float).reshape(-1, 3),
                       np.broadcast_to(np.asarray(capacity, float), len(pairs)).copy(),
                       np.broadcast_to(np.asarray(lever, float), len(pairs)).copy(), fx)


def test_a_block_resting_on_an_anchored_one_hangs_its_weight_on_the_bond():
    net = _net([[0, 0, 0], [0, 0, 1]], [[0, 1]], [[0, 0, 0.5]], 100.0, fixed=[0])
    m = 2.0
    f, mom = StressSolver(net).loads(np.array([[0, 0, 0], [0, 0, -m * G]]), np.zeros((2, 3)))
    np.testing.assert_allclose(f, [[0, 0, m * G]], atol=1e-9)
    np.testing.assert_allclose(mom, 0, atol=1e-9)


def test_a_cantilever_bond_carries_the_weight_and_its_moment():
    arm = 0.8  # from the bond to the loaded block's centre of mass
    net = _net([[0, 0, 0], [2 * arm, 0, 0]], [[0, 1]], [[arm, 0, 0]], 100.0, fixed=[0])
    m = 3.0
    f, mom = StressSolver(net).loads(np.array([[0, 0, 0], [0, 0, -m * G]]), np.zeros((2, 3)))
    np.testing.assert_allclose(f[0], [0, 0, m * G], atol=1e-9)
    # the bond's moment on the block balances its weight's moment about the bond: m g arm about -y
    np.testing.assert_allclose(mom[0], [0, -m * G * arm, 0], atol=1e-9)


def test_a_free_chain_pulled_apart_carries_the_tension_in_every_bond():
    net = _net([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1], [1, 2]], [[0.5, 0, 0], [1.5, 0, 0]], 10.0)
    t = 7.0
    f, mom = StressSolver(net).loads(np.array([[-t, 0, 0], [0, 0, 0], [t, 0, 0]]), np.zeros((3, 3)))
    np.testing.assert_allclose(f, [[-t, 0, 0], [-t, 0, 0]], atol=1e-9)
    np.testing.assert_allclose(mom, 0, atol=1e-9)


def test_parallel_bonds_share_a_load_in_proportion_to_their_capacity():
    net = _net([[0, 0, 0], [0, 0, 1]], [[0, 1], [0, 1]], [[0, 0, 0.5], [0, 0, 0.5]], [1.0, 3.0], fixed=[0])
    f, _ = StressSolver(net).loads(np.array([[0, 0, 0], [0, 0, -8.0]]), np.zeros((2, 3)))
    np.testing.assert_allclose(f[:, 2], [2.0, 6.0], atol=1e-9)


def test_free_fall_loads_nothing():
    rng = np.random.default_rng(0)
    com = rng.random((6, 3))
    pairs = np.array([[i, j] for i in range(6) for j in range(i + 1, 6)])
    net = _net(com, pairs, (com[pairs[:, 0]] + com[pairs[:, 1]]) / 2, 5.0)
    f, mom = StressSolver(net).loads(np.zeros((6, 3)), np.zeros((6, 3)))
    assert np.abs(f).max() == 0 and np.abs(mom).max() == 0


@pytest.mark.parametrize("seed", range(4))
def test_random_network_loads_balance_every_shard_and_are_the_weighted_least_squares(seed):
    rng = np.random.default_rng(seed)
    n = 12
    com = rng.random((n, 3))
    pairs = np.array([[i, j] for i in range(n) for j in range(i + 1, n) if rng.random() < 0.4 or j == i + 1])
    cap = rng.uniform(1, 10, len(pairs))
    lever = rng.uniform(0.05, 0.3, len(pairs))
    net = _net(com, pairs, (com[pairs[:, 0]] + com[pairs[:, 1]]) / 2 + rng.normal(0, 0.02, (len(pairs), 3)),
               cap, lever)
    # balanced external loads: random forces and moments with zero net force and moment
    force = rng.normal(size=(n, 3))
    force -= force.mean(0)
    moment = rng.normal(size=(n, 3))
    moment -= (moment.sum(0) + np.cross(com, force).sum(0)) / n
    f, mom = StressSolver(net).loads(force, moment)
    a = equilibrium_matrix(net).toarray()
    u = np.c_[f, mom].ravel()
    ext = np.c_[force, moment].ravel()
    np.testing.assert_allclose(a @ u, -ext, atol=1e-9)
    # independent: minimum-norm solution of the scaled system (A W^1/2) y = -f, u = W^1/2 y
    w_half = np.sqrt(np.repeat(np.c_[cap, cap * lever**2], 3, axis=1).ravel())
    y = np.linalg.lstsq(a * w_half, -ext, rcond=None)[0]
    np.testing.assert_allclose(u, w_half * y, atol=1e-8)


def test_contact_forces_spread_evenly_keep_their_total_force_and_moment():
    from usdfracture.bullet.cluster import spread_contact_forces

    rng = np.random.default_rng(1)
    points = np.c_[rng.uniform(-1, 1, (40, 2)), np.zeros(40)]  # a footprint on the ground
    forces = np.zeros((40, 3))
    forces[3] = [0.5, 0.0, 100.0]  # the solver put the whole weight on one point
    other = np.where(np.arange(40) < 30, 7, 9)  # two touching bodies: 30 points on one, 10 on the other
    forces[35] = [0.0, 0.0, 10.0]
    spread = spread_contact_forces(points, forces, other)
    for body in (7, 9):
        k = other == body
        np.testing.assert_allclose(spread[k].sum(0), forces[k].sum(0), atol=1e-9)
        np.testing.assert_allclose(np.cross(points[k], spread[k]).sum(0), np.cross(points[k], forces[k]).sum(0),
                                   atol=1e-9)
    assert spread[other == 7][:, 2].max() < 0.5 * 100.0
