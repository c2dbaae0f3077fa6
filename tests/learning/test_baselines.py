"""The paper's baselines with scikit-learn conventions."""
import numpy as np
import pytest
from sklearn.base import clone

from learning.baselines import BASELINE_NAMES, IQRScaledSVR, RBFRidgeRegressor, make_baselines
from learning.deterministic import DeterministicLearningRegressor


def smooth_data(n, seed):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.2, 1.2, (n, 3))
    y = np.column_stack([np.sin(2 * X[:, 0]) * np.cos(X[:, 2]), X[:, 1] ** 2, X[:, 0] * X[:, 1]])
    return X, y


def test_names_and_cloning():
    models = make_baselines(random_state=0)
    assert tuple(models) == BASELINE_NAMES == ("tree", "tree_ensemble", "gpr", "svr_rbf",
                                                "svr_linear", "ridge_rbf")
    for m in models.values():
        assert clone(m).get_params().keys() == m.get_params().keys()
    assert models["tree"].estimator.min_samples_split == 10
    gb = models["tree_ensemble"].estimator
    assert (gb.n_estimators, gb.learning_rate, gb.max_leaf_nodes, gb.min_samples_leaf) == (100, 1.0, 11, 5)
    assert models["gpr"].estimator.max_samples == 2000
    assert models["gpr"].estimator.estimator.normalize_y


def test_each_baseline_fits_and_beats_the_mean_predictor():
    X, y = smooth_data(600, 0)
    Xt, yt = smooth_data(200, 1)
    models = make_baselines(random_state=0)
    models["gpr"].set_params(estimator__max_samples=150)
    models["ridge_rbf"].set_params(lattice_spacing=0.3, ridge=1e-4)
    mean_err = np.sqrt(np.mean((yt - y.mean(0)) ** 2))
    for name, model in models.items():
        pred = model.fit(X, y).predict(Xt)
        assert pred.shape == yt.shape, name
        err = np.sqrt(np.mean((pred - yt) ** 2))
        limit = 0.9 if name == "svr_linear" else 0.5       # a linear model cannot fit x1^2
        assert err < limit * mean_err, (name, err, mean_err)


def test_svr_uses_matlab_defaults_from_the_targets_iqr():
    X, y = smooth_data(200, 2)
    svr = IQRScaledSVR().fit(X, y[:, 0])
    q75, q25 = np.percentile(y[:, 0], [75, 25])
    assert svr.C_ == pytest.approx((q75 - q25) / 1.349)
    assert svr.epsilon_ == pytest.approx((q75 - q25) / 13.49)
    const = IQRScaledSVR().fit(X, np.ones(200))
    assert (const.C_, const.epsilon_) == (1.0, 0.1)


def test_deterministic_learning_approaches_ridge_on_the_same_features():
    X, y = smooth_data(300, 3)
    ridge = RBFRidgeRegressor(ridge=1e-8, lattice_spacing=0.3).fit(X, y)
    dl = DeterministicLearningRegressor(passes=400, lattice_spacing=0.3).fit(X, y)
    few = DeterministicLearningRegressor(passes=3, lattice_spacing=0.3).fit(X, y)
    gap = lambda m: np.sqrt(np.mean((m.predict(X) - ridge.predict(X)) ** 2))   # noqa: E731
    assert gap(dl) < 0.5 * gap(few)
    assert np.sqrt(np.mean((ridge.predict(X) - y) ** 2)) < 0.02


def test_rbf_ridge_refuses_a_normal_matrix_that_cannot_fit_in_memory():
    """17^4 = 83,521 features would need a dense 52 GiB normal matrix: a clear error, no allocation."""
    from learning.errors import LatticeSizeError
    X, y = smooth_data(30, seed=4)
    X4 = np.column_stack([X, X[:, 0]])
    with pytest.raises(LatticeSizeError, match=r"ridge on 83,521 RBF features needs a dense 83,521 x 83,521 "
                                               r"normal matrix \(52.0 GiB\), above the limit of 20,000 features"):
        RBFRidgeRegressor().fit(X4, y)
    from learning.baselines import RIDGE_MAX_FEATURES
    assert 17 ** 3 <= RIDGE_MAX_FEATURES                                   # the paper's lattice fits


def test_baselines_refuse_prediction_before_fit_and_a_wrong_feature_count():
    from sklearn.exceptions import NotFittedError
    X, y = smooth_data(40, seed=5)
    for est in (RBFRidgeRegressor(lattice_spacing=0.6), IQRScaledSVR()):
        with pytest.raises(NotFittedError):
            est.predict(X)
        est.fit(X, y[:, 0])
        with pytest.raises(ValueError, match="X has 2 features, but .* is expecting 3 features"):
            est.predict(X[:, :2])
