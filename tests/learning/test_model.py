"""The trained model: increments, eq 12 estimator (B = -0.8 I), open-loop rollout, .npz files."""
import numpy as np
import pytest

from learning.data import wrap_degrees
from learning.deterministic import DeterministicLearningRegressor
from learning.errors import DataError
from learning.metrics import rollout_error
from learning.model import DynamicsModel, load_model, save_model
from learning.normalization import fit_state_normalizer

from toy_robot import orbit_inputs, simulate


@pytest.fixture(scope="module")
def trained():
    traj = simulate(orbit_inputs(300))
    states = fit_state_normalizer([traj])
    Z, dX = traj.pairs()
    reg = DeterministicLearningRegressor(passes=50, input_low=[0, 0, -180], input_high=[30, 30, 180])
    reg.fit(Z, states.transform_increment(dX))
    return traj, reg, reg.to_model(states)


def test_model_predicts_physical_increments(trained):
    traj, reg, model = trained
    Z, dX = traj.pairs()
    pred = model.predict_increment(Z)
    assert np.allclose(model.state_normalizer.transform_increment(pred), reg.predict(Z))
    assert np.sqrt(np.mean((pred - dX) ** 2)) < 0.02 * np.sqrt(np.mean(dX ** 2))


def test_save_load_round_trip_is_exact(trained, tmp_path):
    traj, _, model = trained
    path = save_model(model, tmp_path / "model.npz")
    back = load_model(path)
    Z, _ = traj.pairs()
    assert np.array_equal(back.weights, model.weights)
    assert back.lattice == model.lattice and back.input_normalizer == model.input_normalizer
    assert np.array_equal(back.predict_increment(Z), model.predict_increment(Z))
    assert back.settings["passes"] == 50


def test_bad_model_file_raises_data_error(tmp_path):
    np.savez(tmp_path / "x.npz", something=np.zeros(3))
    with pytest.raises(DataError, match="x.npz"):
        load_model(tmp_path / "x.npz")


@pytest.mark.parametrize("content, reason", [
    (b"this is not an npz file\n", "not an .npz archive"),   # numpy took it for a pickle: "load it unsafely"
    (b"", "not an .npz archive"),
    (b"PK\x03\x04truncated", "not an .npz archive"),
])
def test_a_file_that_is_no_model_says_so_not_how_to_unpickle_it(tmp_path, content, reason):
    (tmp_path / "m.npz").write_bytes(content)
    with pytest.raises(DataError) as info:
        load_model(tmp_path / "m.npz")
    message = str(info.value)
    assert message.startswith(f"{tmp_path / 'm.npz'}: not a softsim model file: {reason}"), message
    assert "pickle" not in message


def test_an_npz_without_the_model_arrays_names_what_it_lacks(tmp_path):
    np.savez(tmp_path / "x.npz", something=np.zeros(3))
    with pytest.raises(DataError, match=r"not a softsim model file: it lacks the array\(s\) \['weights', 'settings'\] "
                                        r"\(it holds \['something'\]\)"):
        load_model(tmp_path / "x.npz")


def test_rollout_is_open_loop_from_the_initial_state(trained):
    traj, _, model = trained
    X = model.rollout(traj.states[0], traj.inputs[:40])
    assert X.shape == (41, 3) and np.array_equal(X[0], traj.states[0])
    x = traj.states[0].copy()                      # the same recursion, written out
    for k in range(40):
        z = np.array([[*traj.inputs[k], wrap_degrees(x[2])]])
        x = x + model.predict_increment(z)[0]
        x[2] = wrap_degrees(x[2])
    assert np.allclose(X[-1], x)
    err = rollout_error(X, traj.states[:41])
    assert err["position_rmse_mm"] < 5.0 and err["theta_rmse_deg"] < 5.0


def test_estimator_of_eq_12_contracts_the_error_by_1_plus_b(trained):
    traj, _, model = trained
    states, inputs = traj.states[:100], traj.inputs[:99]
    b = -0.8
    Xb = model.estimate(states, inputs, b=b)
    Z = np.column_stack([inputs, states[:-1, 2]])
    model_error = model.predict_increment(Z) - np.diff(states, axis=0)
    model_error[:, 2] = wrap_degrees(model_error[:, 2])
    eps = Xb - states
    eps[:, 2] = wrap_degrees(eps[:, 2])
    assert np.allclose(eps[1:], (1 + b) * eps[:-1] + model_error, atol=1e-9)
    assert np.abs(eps).max() <= np.abs(model_error).max() / (1 - abs(1 + b)) + 1e-9


def test_unstable_b_is_rejected(trained):
    traj, _, model = trained
    with pytest.raises(ValueError, match="stable range"):
        model.estimate(traj.states[:5], traj.inputs[:4], b=0.8)     # the paper's printed sign


def test_model_checks_weight_shape():
    from learning.rbf import RBFLattice
    with pytest.raises(ValueError, match="rows"):
        DynamicsModel(RBFLattice(), np.zeros((10, 3)))
