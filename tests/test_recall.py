"""The cluster model's stress solver that recalls earlier solves (usdfracture.bullet.recall): a
load in the span of the kept ones is answered without a solve and as the direct solve answers it;
any other load is solved directly."""
import numpy as np

from usdfracture.bullet.recall import RECALL_TOLERANCE, RecallingSolver
from usdfracture.mechanics.stress import BondNetwork, StressSolver


def _grid(n=4, seed=0):
    """An n x n x n lattice of unit shards, each bonded to its six neighbours, none anchored."""
    rng = np.random.default_rng(seed)
    idx = np.arange(n**3).reshape(n, n, n)
    com = np.argwhere(np.ones((n, n, n))).astype(float) + 0.05 * rng.standard_normal((n**3, 3))
    pairs = np.concatenate([np.stack([idx.take(range(n - 1), axis=a).ravel(), idx.take(range(1, n), axis=a).ravel()], 1)
                            for a in range(3)])
    frame = np.broadcast_to(np.eye(3), (len(pairs), 3, 3)).copy()
    stiffness = 1.0 + rng.random((len(pairs), 6))
    return BondNetwork(com, pairs, 0.5 * (com[pairs[:, 0]] + com[pairs[:, 1]]), frame, stiffness,
                       np.zeros(len(com), bool))


def test_a_load_in_the_span_of_earlier_ones_is_recalled_and_matches_the_direct_solve():
    net = _grid()
    rng = np.random.default_rng(1)
    direct, recalling = StressSolver(net), RecallingSolver(net)
    loads = [(rng.standard_normal((len(net.com), 3)), rng.standard_normal((len(net.com), 3))) for _ in range(2)]
    for f, m in loads:
        recalling.loads(f, m)
    assert (recalling.solves, recalling.recalled) == (2, 0)
    mix = (0.3 * loads[0][0] - 2.0 * loads[1][0], 0.3 * loads[0][1] - 2.0 * loads[1][1])
    got, want = recalling.loads(*mix), direct.loads(*mix)
    assert (recalling.solves, recalling.recalled) == (2, 1)  # no new solve
    scale = max(np.abs(w).max() for w in want)
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, atol=1e-6 * scale)


def test_a_load_outside_that_span_is_solved_directly():
    net = _grid()
    rng = np.random.default_rng(2)
    direct, recalling = StressSolver(net), RecallingSolver(net)
    f0, m0 = rng.standard_normal((len(net.com), 3)), rng.standard_normal((len(net.com), 3))
    recalling.loads(f0, m0)
    f1, m1 = f0.copy(), m0.copy()
    f1[3, 2] += 1e-6 * np.abs(f0).max()  # a change far above the recall tolerance
    assert 1e-6 > 100 * RECALL_TOLERANCE
    got, want = recalling.loads(f1, m1), direct.loads(f1, m1)
    assert (recalling.solves, recalling.recalled) == (2, 0)
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)  # the direct solve itself
