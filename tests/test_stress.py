"""Bond loads of an intact piece (usdfracture.mechanics.stress) against statics worked by hand and an
independent dense least-squares solve; capacities and the combined criterion; progressive failure."""
import numpy as np

import usdfracture as uf
import pytest

from usdfracture.mechanics.stress import (BondNetwork, StressSolver, coulomb_friction, equilibrium_matrix,
                                progressive_failure, round_share, stiffness_matrix, utilisation)

G = 9.81


def _net(com, pairs, point, stiffness=1.0, frame=None, fixed=()):
    """A network with isotropic bond stiffness (6 equal weights scaled by ``stiffness`` per bond)
    and bond axes ``frame`` (default: normal along the pair, from the first shard to the second)."""
    com = np.asarray(com, float)
    pairs = np.asarray(pairs, int).reshape(-1, 2)
    fx = np.zeros(len(com), bool)
    fx[list(fixed)] = True
    if frame is None:
        frame = []
        for a, b in pairs:
            n = (com[b] - com[a]) / np.linalg.norm(com[b] - com[a])
            e1 = np.cross(n, np.eye(3)[np.argmin(np.abs(n))])
            e1 /= np.linalg.norm(e1)
            frame.append(np.stack([n, e1, np.cross(n, e1)], axis=1))
    k = np.broadcast_to(np.asarray(stiffness, float).reshape(-1, 1), (len(pairs), 6)).copy()
    return BondNetwork(com, pairs, np.asarray(point, float).reshape(-1, 3), np.asarray(frame, float), k, fx)


def test_a_block_resting_on_an_anchored_one_hangs_its_weight_on_the_bond():
    net = _net([[0, 0, 0], [0, 0, 1]], [[0, 1]], [[0, 0, 0.5]], fixed=[0])
    m = 2.0
    f, mom = StressSolver(net).loads(np.array([[0, 0, 0], [0, 0, -m * G]]), np.zeros((2, 3)))
    np.testing.assert_allclose(f, [[0, 0, m * G]], atol=1e-9)
    np.testing.assert_allclose(mom, 0, atol=1e-9)
    # in the bond's axes the bond pushes the upper block away from the lower one: compression
    local = StressSolver(net).local_loads(np.array([[0, 0, 0], [0, 0, -m * G]]), np.zeros((2, 3)))
    np.testing.assert_allclose(local[0, 0], m * G)


def test_a_cantilever_bond_carries_the_weight_and_its_moment():
    arm = 0.8  # from the bond to the loaded block's centre of mass
    net = _net([[0, 0, 0], [2 * arm, 0, 0]], [[0, 1]], [[arm, 0, 0]], fixed=[0])
    m = 3.0
    f, mom = StressSolver(net).loads(np.array([[0, 0, 0], [0, 0, -m * G]]), np.zeros((2, 3)))
    np.testing.assert_allclose(f[0], [0, 0, m * G], atol=1e-9)
    # the bond's moment on the block balances its weight's moment about the bond: m g arm about -y
    np.testing.assert_allclose(mom[0], [0, -m * G * arm, 0], atol=1e-9)


def test_a_free_chain_pulled_apart_carries_the_tension_in_every_bond():
    net = _net([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1], [1, 2]], [[0.5, 0, 0], [1.5, 0, 0]])
    t = 7.0
    solver = StressSolver(net)
    f, mom = solver.loads(np.array([[-t, 0, 0], [0, 0, 0], [t, 0, 0]]), np.zeros((3, 3)))
    np.testing.assert_allclose(f, [[-t, 0, 0], [-t, 0, 0]], atol=1e-9)
    np.testing.assert_allclose(mom, 0, atol=1e-9)
    local = solver.local_loads(np.array([[-t, 0, 0], [0, 0, 0], [t, 0, 0]]), np.zeros((3, 3)))
    np.testing.assert_allclose(local[:, 0], -t)  # F_n < 0: tension


def test_parallel_bonds_share_a_load_in_proportion_to_their_stiffness():
    net = _net([[0, 0, 0], [0, 0, 1]], [[0, 1], [0, 1]], [[0, 0, 0.5], [0, 0, 0.5]], [1.0, 3.0], fixed=[0])
    f, _ = StressSolver(net).loads(np.array([[0, 0, 0], [0, 0, -8.0]]), np.zeros((2, 3)))
    np.testing.assert_allclose(f[:, 2], [2.0, 6.0], atol=1e-9)


def test_free_fall_loads_nothing():
    rng = np.random.default_rng(0)
    com = rng.random((6, 3))
    pairs = np.array([[i, j] for i in range(6) for j in range(i + 1, 6)])
    net = _net(com, pairs, (com[pairs[:, 0]] + com[pairs[:, 1]]) / 2)
    f, mom = StressSolver(net).loads(np.zeros((6, 3)), np.zeros((6, 3)))
    assert np.abs(f).max() == 0 and np.abs(mom).max() == 0


@pytest.mark.parametrize("seed", range(4))
def test_random_network_loads_balance_every_shard_and_are_the_weighted_least_squares(seed):
    rng = np.random.default_rng(seed)
    n = 12
    com = rng.random((n, 3))
    pairs = np.array([[i, j] for i in range(n) for j in range(i + 1, n) if rng.random() < 0.4 or j == i + 1])
    frame = np.linalg.qr(rng.normal(size=(len(pairs), 3, 3)))[0]  # arbitrary bond axes
    net = BondNetwork(com, pairs, (com[pairs[:, 0]] + com[pairs[:, 1]]) / 2 + rng.normal(0, 0.02, (len(pairs), 3)),
                      frame, rng.uniform(0.1, 10, (len(pairs), 6)), np.zeros(n, bool))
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
    # independent: minimum-norm solution of the scaled system (A W^1/2) y = -f, u = W^1/2 y, with
    # W^1/2 from each bond's axes and weights
    w = stiffness_matrix(net).toarray()
    vals, vecs = np.linalg.eigh(w)
    w_half = vecs @ np.diag(np.sqrt(np.maximum(vals, 0))) @ vecs.T
    y = np.linalg.lstsq(a @ w_half, -ext, rcond=None)[0]
    np.testing.assert_allclose(u, w_half @ y, atol=1e-8)


def test_utilisation_reads_each_component_against_its_capacity():
    cap = np.array([[10.0, 100.0, 20.0, 1.0, 2.0, 4.0, 0.0]])
    load = lambda *x: np.array([x], float)  # noqa: E731  (F_n, F_e1, F_e2, M_n, M_e1, M_e2)
    assert utilisation(load(-5, 0, 0, 0, 0, 0), cap)[0] == pytest.approx(0.5)  # tension 5 of 10
    assert utilisation(load(50, 0, 0, 0, 0, 0), cap)[0] == pytest.approx(0.5)  # compression 50 of 100
    assert utilisation(load(0, 6, 8, 0, 0, 0), cap)[0] == pytest.approx(0.5)  # shear |(6, 8)| of 20
    assert utilisation(load(0, 0, 0, 2, 0, 0), cap)[0] == pytest.approx(0.5)  # torsion 2 of 4
    assert utilisation(load(0, 0, 0, 0, 0.5, 0), cap)[0] == pytest.approx(0.5)  # bending about e1
    assert utilisation(load(0, 0, 0, 0, 0, 1.0), cap)[0] == pytest.approx(0.5)  # bending about e2
    # compression across a face raises its shear capacity by friction: 20 + 0.5 * 40
    friction = cap.copy()
    friction[0, 6] = 0.5
    assert utilisation(load(40, 20, 0, 0, 0, 0), friction)[0] == pytest.approx(0.5)
    # tension across it: no friction, and the tension adds to the principal stress (Rankine)
    assert utilisation(load(-1, 20, 0, 0, 0, 0), friction)[0] == pytest.approx(0.05 + np.sqrt(0.05**2 + 1))
    # an isotropic joint (breakForce / breakTorque only) compares magnitudes, as PhysX does
    iso = np.array([[10.0, 10.0, 10.0, 1.0, 1.0, 1.0, 0.0]])
    assert utilisation(load(6, 8, 0, 0, 0, 0), iso, np.array([True]))[0] == pytest.approx(1.0)
    assert utilisation(load(6, 8, 0, 0, 0, 0), iso, np.array([False]))[0] == pytest.approx(0.8)


@pytest.mark.parametrize("sides", [(1.0, 1.0), (3.0, 1.0), (0.4, 0.1)])
def test_bending_and_torsion_together_break_a_face_at_its_peak_principal_stress(sides):
    """A rectangular face (a x b) bent about its long axis by M and twisted by T: the corner fibre
    carries sigma = M / Z (Z = a b^2 / 6) and the middle of the long side tau = T / (alpha a b^2)
    (Saint-Venant's series, written out here). Where they meet, the largest principal stress is
    sigma / 2 + sqrt(sigma^2 / 4 + tau^2): the bond breaks when that reaches the tensile strength
    (the shear strength equal to it), neither load alone near its own capacity."""
    from usdfracture.mechanics.bonds import Strength, find_bonds

    a, b = sides
    fr = uf.fracture(uf.Box(size=(2.0, a, b)), sites=[[-0.5, 0, 0], [0.5, 0, 0]])
    bonds = find_bonds(fr)
    st = 1e6
    cap = bonds.capacities(Strength(st, 10 * st, st))
    n = np.arange(1, 400, 2)
    k = a / b
    beta = (1 - 192 / (np.pi**5 * k) * (np.tanh(n * np.pi * k / 2) / n**5).sum()) / 3
    alpha = beta / (1 - 8 / np.pi**2 * (2 * np.exp(-n * np.pi * k / 2) / (1 + np.exp(-n * np.pi * k)) / n**2).sum())
    z, zt = a * b * b / 6, alpha * a * b * b
    assert bonds.section_moduli[0, 0] == pytest.approx(z)  # e1 is the long side: M_e1 bends about it
    for sigma, tau in ((0.6 * st, 0.5 * st), (0.3 * st, 0.8 * st), (0.9 * st, 0.2 * st)):
        local = np.zeros((1, 6))
        local[0, 3] = tau * zt
        local[0, 4] = sigma * z
        expected = (sigma / 2 + np.sqrt(sigma**2 / 4 + tau**2)) / st
        assert utilisation(local, cap)[0] == pytest.approx(expected, rel=1e-3)
        assert max(sigma, tau) / st < expected  # each alone would hold less


def test_coulomb_friction_makes_the_worst_inclined_face_crush_at_the_compressive_strength():
    """Uniaxial compression s on a face inclined at theta: normal s cos^2, shear s sin cos. With
    cohesion c and the friction from ``coulomb_friction``, the first face to slip does at s = sc."""
    c, sc = 1.0, 10.0
    mu = coulomb_friction(sc, c)
    theta = np.linspace(0.01, np.pi / 2 - 0.01, 20001)
    # the stress at which each inclination slips: s (sin cos - mu cos^2) = c
    margin = np.sin(theta) * np.cos(theta) - mu * np.cos(theta) ** 2
    slips = np.where(margin > 0, c / np.where(margin > 0, margin, 1), np.inf)
    assert slips.min() == pytest.approx(sc, rel=1e-6)
    assert coulomb_friction(1.0, 1.0) == 0.0  # compression no stronger than twice the cohesion


def test_progressive_failure_breaks_the_weakest_first_and_stops_when_a_part_comes_loose():
    """A chain of 5 hanging from an anchored top: every bond over its tensile capacity, the top one
    most; only the top breaks (the rest then falls free: nothing is left to hold)."""
    com = np.array([[0, 0, -k] for k in range(6)], float)
    pairs = np.array([[k, k + 1] for k in range(5)])
    net = _net(com, pairs, (com[pairs[:, 0]] + com[pairs[:, 1]]) / 2, fixed=[0])
    weight = np.zeros((6, 3))
    weight[1:, 2] = -1.0
    cap = np.tile([1.0, 100, 100, 100, 100, 100, 0.0], (5, 1))  # tension 1 N: bonds carry 5, 4, 3, 2, 1 N
    failure = progressive_failure(net, cap, np.zeros(5, bool), weight, np.zeros((6, 3)))
    np.testing.assert_array_equal(failure.broken, [0])
    np.testing.assert_allclose(-failure.loads[:, 0], [5, 4, 3, 2, 1], atol=1e-9)
    # two parallel bonds holding one block: when the weaker goes, the other takes its load too
    net = _net([[0, 0, 0], [0, 0, -1]], [[0, 1], [0, 1]], [[0, 0, -0.5], [0, 0, -0.5]], [1.0, 1.0], fixed=[0])
    cap = np.array([[0.9, 100, 100, 100, 100, 100, 0], [1.2, 100, 100, 100, 100, 100, 0]], float)
    failure = progressive_failure(net, cap, np.zeros(2, bool), np.array([[0, 0, 0], [0, 0, -2.0]]), np.zeros((2, 3)))
    np.testing.assert_array_equal(failure.broken, [0, 1])  # 1 N each: the 0.9 one goes, then 2 N on 1.2
    assert round_share(0) == pytest.approx(0.999) and round_share(12) == 0.0


def test_contact_forces_spread_over_a_patch_keep_their_total_force_and_moment():
    """The solver put the whole weight on one point of a footprint; spread over the footprint's
    faces (weights: their areas) the force and its moment stay, and no face takes most of it."""
    from usdfracture.bullet.statics import spread_forces

    rng = np.random.default_rng(1)
    points = np.c_[rng.uniform(-1, 1, (40, 2)), np.zeros(40)]
    area = rng.uniform(0.5, 2.0, 40)
    force = np.array([0.5, 0.0, 100.0])
    at = np.array([0.3, -0.2, 0.0])
    spread = spread_forces(points, area, force, np.cross(at, force))
    np.testing.assert_allclose(spread.sum(0), force, atol=1e-9)
    np.testing.assert_allclose(np.cross(points, spread).sum(0), np.cross(at, force), atol=1e-9)
    assert spread[:, 2].max() < 0.2 * force[2]
    # a uniform pressure on a symmetric footprint is spread by area
    grid = np.array([[x, y, 0.0] for x in (-1, 1) for y in (-1, 1)])
    even = spread_forces(grid, np.array([1.0, 2.0, 2.0, 1.0]), np.array([0, 0, 6.0]), np.zeros(3))
    np.testing.assert_allclose(even[:, 2], [1.0, 2.0, 2.0, 1.0], atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_bending_at_any_angle_is_bounded_by_the_extreme_corner_and_the_sum_of_both(seed):
    """A face's peak bending stress under a moment (M1, M2) about its axes is the largest of
    |M1 y / I1 - M2 x / I2| over its corners; read off the four moduli (about e1, e2 and the two
    diagonals) it is never lower, exact at the four angles, and never above adding the two bendings."""
    from usdfracture.mechanics.bonds import diagonal_moduli
    from usdfracture.mechanics.stress import bending_ratio

    rng = np.random.default_rng(seed)
    k = int(rng.integers(3, 9))
    corners = rng.normal(size=(k, 2)) * rng.uniform(0.1, 2.0, size=2)
    x, y = corners[:, 0] - corners[:, 0].mean(), corners[:, 1] - corners[:, 1].mean()
    i1, i2 = rng.uniform(0.5, 2.0, size=(2, 1))
    owner = np.zeros(k, int)
    z1, z2 = i1[0] / np.abs(y).max(), i2[0] / np.abs(x).max()
    zd = [diagonal_moduli(x, y, owner, i1, i2, a)[0] for a in (0.25 * np.pi, 0.75 * np.pi)]
    angles = np.r_[np.arange(8) * 0.25 * np.pi, rng.uniform(0, 2 * np.pi, 200)]
    m1, m2 = 3.0 * np.cos(angles), 3.0 * np.sin(angles)
    exact = np.abs(np.outer(m1, y / i1[0]) - np.outer(m2, x / i2[0])).max(axis=1)
    capacity = np.tile([z1, zd[0], z2, zd[1]], (len(angles), 1))
    bound = bending_ratio(m1, m2, capacity)
    assert np.all(bound >= exact * (1 - 1e-12))
    assert np.all(bound <= (np.abs(m1) / z1 + np.abs(m2) / z2) * (1 + 1e-12))
    np.testing.assert_allclose(bound[:8], exact[:8], rtol=1e-12)
