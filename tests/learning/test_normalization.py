"""Normalisation to the lattice box [-1.2, 1.2] as a fitted, stored transform."""
import json

import numpy as np
import pytest

from learning.normalization import Normalizer, fit_state_normalizer, paper_input_normalizer
from learning.data import Trajectory


def test_fit_maps_data_min_max_to_the_feature_range_and_inverts():
    X = np.random.default_rng(0).uniform([-5, 10, 100], [5, 40, 400], (50, 3))
    n = Normalizer().fit(X)
    Z = n.transform(X)
    assert np.allclose(Z.min(axis=0), -1.2) and np.allclose(Z.max(axis=0), 1.2)
    assert np.allclose(n.inverse_transform(Z), X)


def test_increments_scale_without_offset():
    n = Normalizer.from_bounds([0, -180], [30, 180])
    x0, x1 = np.array([[3.0, 10.0]]), np.array([[7.0, -20.0]])
    assert np.allclose(n.transform(x1) - n.transform(x0), n.transform_increment(x1 - x0))
    assert np.allclose(n.inverse_transform_increment(n.transform_increment(x1 - x0)), x1 - x0)


def test_fixed_bounds_survive_fit_and_dict_round_trip():
    n = paper_input_normalizer(0, 30)
    n.fit(np.array([[5.0, 6.0, 7.0]]))
    assert np.allclose(n.transform([[0, 30, 0]]), [[-1.2, 1.2, 0.0]])
    back = Normalizer.from_dict(json.loads(json.dumps(n.to_dict())))
    assert back == n
    assert np.array_equal(back.transform([[1.0, 2.0, 3.0]]), n.transform([[1.0, 2.0, 3.0]]))


def test_constant_column_is_centred_not_divided_by_zero():
    n = Normalizer().fit(np.array([[1.0, 5.0], [2.0, 5.0]]))
    Z = n.transform([[1.5, 5.0]])
    assert np.all(np.isfinite(Z)) and Z[0, 1] == 0.0


def test_state_normalizer_uses_data_for_positions_and_fixed_theta():
    t = Trajectory(np.zeros((1, 2)), np.array([[-100.0, 0.0, 10.0], [300.0, 50.0, 20.0]]))
    n = fit_state_normalizer([t])
    assert np.allclose(n.low, [-100, 0, -180]) and np.allclose(n.high, [300, 50, 180])


def test_misuse_is_reported():
    with pytest.raises(RuntimeError, match="not fitted"):
        Normalizer().transform([[1.0]])
    with pytest.raises(ValueError, match="columns"):
        paper_input_normalizer().transform([[1.0, 2.0]])
    with pytest.raises(ValueError, match="non-finite"):
        Normalizer().fit([[np.nan]])
    with pytest.raises(ValueError):
        Normalizer(low=[0.0])
