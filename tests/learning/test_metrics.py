"""The paper's error E and the rollout errors."""
import numpy as np
import pytest

from learning.metrics import paper_error, physical_error, rmse, rollout_error
from learning.normalization import Normalizer


def test_paper_error_is_root_mean_square_per_state():
    pred = np.array([[1.0, 0.0, 2.0], [3.0, 0.0, 2.0]])
    true = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert np.allclose(paper_error(pred, true), [np.sqrt(5.0), 0.0, 2.0])
    assert paper_error(np.array([1.0, 1.0]), np.array([0.0, 0.0])) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="shape"):
        paper_error(pred, true[:1])


def test_physical_error_undoes_the_normalisation_scale():
    n = Normalizer.from_bounds([0, 0, -180], [100, 100, 180])
    pred, true = np.array([[0.024, 0.0, 0.024]]), np.zeros((1, 3))
    assert np.allclose(physical_error(pred, true, n), [1.0, 0.0, 3.6])


def test_rollout_error_wraps_angles():
    true = np.array([[0.0, 0.0, 179.0], [3.0, 4.0, -179.0]])
    pred = np.array([[0.0, 0.0, -179.0], [0.0, 0.0, 179.0]])
    err = rollout_error(pred, true)
    assert err["final_position_error_mm"] == pytest.approx(5.0)
    assert err["theta_rmse_deg"] == pytest.approx(2.0)
    assert err["position_rmse_mm"] == pytest.approx(np.sqrt(12.5))
    assert np.allclose(rmse(pred, true, angle_columns=(2,)), err["per_state_rmse"])
