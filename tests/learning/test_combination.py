"""Weight combination, eq 11: W_j = sum_l (k_j^l / k_j) W-bar_j^l, zero where k_j = 0."""
import numpy as np
import pytest

from learning.combination import combine_weights, trajectory_excitation
from learning.rbf import RBFLattice


def test_eq_11_by_hand():
    W1 = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0], [4.0, 40.0]])
    W2 = np.array([[5.0, 50.0], [6.0, 60.0], [7.0, 70.0], [8.0, 80.0]])
    k1 = np.array([1.0, 0.5, 0.0, 0.0])
    k2 = np.array([0.0, 0.5, 0.25, 0.0])
    W = combine_weights([W1, W2], [k1, k2])
    assert np.allclose(W[0], W1[0])                       # only trajectory 1 excited node 0
    assert np.allclose(W[1], 0.5 * W1[1] + 0.5 * W2[1])
    assert np.allclose(W[2], W2[2])
    assert np.array_equal(W[3], [0.0, 0.0])               # never excited -> 0


def test_one_dimensional_weights_and_sum_mode_statistic():
    lat = RBFLattice(-1.2, 1.2, 0.3)
    rng = np.random.default_rng(0)
    Za = rng.uniform(-1.2, 0.0, (30, 3))
    Zb = np.repeat(rng.uniform(0.0, 1.2, (1, 3)), 30, axis=0)     # one point visited 30 times
    ea, eb = trajectory_excitation(lat, Za), trajectory_excitation(lat, Zb)
    assert np.allclose(ea["max"], lat.activations(Za).max(0), atol=1e-6)
    assert np.allclose(eb["sum"], lat.activations(Zb).sum(0), atol=1e-5)
    Wa, Wb = np.ones(lat.n_nodes), -np.ones(lat.n_nodes)
    w_max = combine_weights([Wa, Wb], [ea, eb], mode="max")
    w_sum = combine_weights([Wa, Wb], [ea, eb], mode="sum")
    assert w_max.shape == (lat.n_nodes,)
    shared = (ea["max"] > 1e-3) & (eb["max"] > 1e-3)
    # repeated visits weigh trajectory b more in "sum" mode than in "max" mode
    assert np.all(w_sum[shared] < w_max[shared])


def test_invalid_combinations_are_rejected():
    with pytest.raises(ValueError, match="mode"):
        combine_weights([np.zeros(2)], [np.ones(2)], mode="mean")
    with pytest.raises(ValueError, match="one excitation per weight set"):
        combine_weights([np.zeros(2)], [])
    with pytest.raises(ValueError, match="shape"):
        combine_weights([np.zeros(2), np.zeros(3)], [np.ones(2), np.ones(3)])
    with pytest.raises(ValueError, match="non-negative"):
        combine_weights([np.zeros(2)], [-np.ones(2)])
