"""The RLS identifier reaches the least-squares weights in one pass; the information-weighted
combination is the joint fit and beats eq 11's average; eta and the ridge are chosen on held-out
steps. Synthetic systems with known dynamics (tests/learning/toy_robot.py)."""
import numpy as np
import pytest

from learning.baselines import RBFRidgeRegressor
from learning.combination import combine_weights, trajectory_excitation
from learning.normalization import paper_input_normalizer
from learning.rbf import RBFLattice
from learning.recursive import (RecursiveLeastSquares, RLSDeterministicRegressor, RLSDeterministicRegressorCV,
                                combine_information, rls_covariance, validation_split)

from toy_robot import orbit_inputs, simulate

SMALL = RBFLattice(-1.2, 1.2, 0.4, width=0.4)           # 7^3 = 343 nodes: dense P affordable


def _pairs(traj):
    Z, dX = traj.pairs()
    return paper_input_normalizer().transform(Z), dX


def _random_traj(n, seed, low=0.0, high=30.0):
    rng = np.random.default_rng(seed)
    return simulate(rng.uniform(low, high, (n, 2)))


def test_rls_covariance_recursion_equals_the_batch_least_squares_solution_after_one_pass():
    Zn, dX = _pairs(_random_traj(300, 1))
    ridge, ts = 1e-2, 1.0
    W_rec, P = rls_covariance(SMALL, Zn, dX, ridge=ridge, ts=ts)
    S = SMALL.activations(Zn) * (np.linalg.norm(  # the sparse cutoff (4 widths) as in the recursion
        Zn[:, None, :] - SMALL.centres[None], axis=2) <= 4 * SMALL.width)
    W_batch = np.linalg.solve(ts ** 2 * S.T @ S + ridge * np.eye(SMALL.n_nodes), ts * S.T @ dX)
    np.testing.assert_allclose(W_rec, W_batch, rtol=1e-6, atol=1e-8 * np.abs(W_batch).max())
    # P is the inverse of the information matrix
    np.testing.assert_allclose(P @ (S.T @ S + ridge * np.eye(SMALL.n_nodes)), np.eye(SMALL.n_nodes), atol=1e-6)
    # the information form and scikit-learn-style ridge on the same features give the same weights
    W_info = RecursiveLeastSquares(SMALL, ridge, ts).update(Zn, dX).weights()
    np.testing.assert_allclose(W_info, W_batch, rtol=1e-8, atol=1e-10 * np.abs(W_batch).max())
    ridge_est = RBFRidgeRegressor(ridge=ridge, lattice_spacing=0.4, width=0.4, normalize=False).fit(Zn, dX)
    np.testing.assert_allclose(ridge_est.weights_, W_batch, rtol=1e-8, atol=1e-10 * np.abs(W_batch).max())


def test_information_form_can_be_read_at_any_step_and_continues_in_chunks():
    Zn, dX = _pairs(_random_traj(200, 2))
    rls = RecursiveLeastSquares(SMALL, 1e-3).update(Zn[:120], dX[:120])
    W_120 = rls.weights()
    np.testing.assert_allclose(W_120, rls_covariance(SMALL, Zn[:120], dX[:120], ridge=1e-3)[0], rtol=1e-6, atol=1e-9)
    rls.update(Zn[120:], dX[120:])
    np.testing.assert_allclose(rls.weights(), RecursiveLeastSquares(SMALL, 1e-3).update(Zn, dX).weights(), atol=1e-10)
    assert rls.n_pairs == 200


def _two_orbits():
    """Two trajectories exciting overlapping parts of the (l1, l2, theta) box."""
    a = simulate(orbit_inputs(400, phase=0.0, centre=11.0, amplitude=8.0))
    b = simulate(orbit_inputs(400, phase=1.3, centre=19.0, amplitude=8.0), x0=(0.0, 0.0, 40.0))
    return a, b


def test_information_combination_equals_the_joint_fit_and_beats_eq_11_on_the_union():
    a, b = _two_orbits()
    ridge = 1e-3
    parts = [_pairs(t) for t in (a, b)]
    rls = [RecursiveLeastSquares(SMALL, ridge).update(Zn, dX) for Zn, dX in parts]
    Ws = [r.weights() for r in rls]
    W_info = combine_information(Ws, [r.information_matrix() for r in rls])
    Z_all = np.concatenate([p[0] for p in parts])
    dX_all = np.concatenate([p[1] for p in parts])
    W_joint = RecursiveLeastSquares(SMALL, 2 * ridge).update(Z_all, dX_all).weights()
    np.testing.assert_allclose(W_info, W_joint, rtol=1e-7, atol=1e-9 * np.abs(W_joint).max())
    W_eq11 = combine_weights(Ws, [trajectory_excitation(SMALL, Zn) for Zn, _ in parts], "max")
    # the estimator's fit_trajectories is the same combination
    est = RLSDeterministicRegressor(ridge=ridge, lattice_spacing=0.4, width=0.4, normalize=False)
    est.fit_trajectories(parts)
    np.testing.assert_allclose(est.weights_, W_joint, rtol=1e-7, atol=1e-9 * np.abs(W_joint).max())

    def error(W):   # on the union: the training pairs of both trajectories, and the true f there
        pred = SMALL.evaluate(W, Z_all)
        return np.sqrt(np.mean((pred - dX_all) ** 2, axis=0))

    e_info, e_eq11 = error(W_info), error(W_eq11)
    assert np.all(e_info < 0.5 * e_eq11), (e_info, e_eq11)


def test_rls_estimator_fits_known_dynamics_in_one_pass():
    train = _random_traj(1500, 4)
    test = _random_traj(300, 5)
    Z, dX = train.pairs()
    est = RLSDeterministicRegressor(ridge=1e-3, lattice_spacing=0.3, width=0.3,
                                    input_low=[0, 0, -180], input_high=[30, 30, 180]).fit(Z, dX)
    Zt, dXt = test.pairs()
    rel = np.sqrt(np.mean((est.predict(Zt) - dXt) ** 2, axis=0)) / np.std(dXt, axis=0)
    assert np.all(rel < 0.1), rel
    model = est.to_model()
    np.testing.assert_allclose(model.predict_increment(Zt), est.predict(Zt), atol=1e-12)
    assert model.settings["learning_law"] == "rls"


def test_validation_split_holds_out_whole_blocks():
    mask = validation_split(100, 0.2, 10)
    assert mask.sum() == 20 and mask[40:50].all() and mask[90:].all() and not mask[:40].any()
    short = validation_split(15, 0.2, 10)
    assert short.sum() == 3 and short[-3:].all()
    with pytest.raises(ValueError, match="fraction"):
        validation_split(100, 1.5, 10)


def test_cv_chooses_the_width_and_ridge_on_held_out_steps():
    rng = np.random.default_rng(7)
    train = _random_traj(500, 6)
    Z, dX = train.pairs()
    noisy = dX + rng.normal(0.0, 0.3 * np.std(dX, axis=0), dX.shape)   # noise: more ridge, wider units
    cv = RLSDeterministicRegressorCV(eta_factors=(1.0, 1.5), ridges=(1e-4, 1e-1, 10.0), lattice_spacing=0.4,
                                     input_low=[0, 0, -180], input_high=[30, 30, 180]).fit(Z, noisy)
    assert len(cv.validation_errors_) == 6
    best = min(cv.validation_errors_, key=lambda r: r["score"])
    assert (cv.ridge_, cv.width_) == (best["ridge"], best["eta_factor"] * 0.4)
    test = _random_traj(300, 8)
    Zt, dXt = test.pairs()
    scores = {}
    for r in cv.validation_errors_:   # the chosen pair is near the best on fresh data too
        est = RLSDeterministicRegressor(ridge=r["ridge"], lattice_spacing=0.4, width=r["eta_factor"] * 0.4, cutoff=3.0,
                                        input_low=[0, 0, -180], input_high=[30, 30, 180]).fit(Z, noisy)
        scores[(r["eta_factor"], r["ridge"])] = np.mean(np.sqrt(np.mean((est.predict(Zt) - dXt) ** 2, axis=0))
                                                        / np.std(dXt, axis=0))
    chosen = scores[(best["eta_factor"], best["ridge"])]
    assert chosen <= 1.25 * min(scores.values()), (chosen, scores)   # near the best on fresh data
    assert chosen <= 0.25 * max(scores.values()), (chosen, scores)   # far from the worst


def test_rls_averages_white_measurement_noise_away_like_one_over_root_n():
    """Known dynamics, states measured with white noise (sigma 0.5 mm / 0.5 deg): the targets' noise
    has std sigma*sqrt(2) per increment, yet the noisy fit stays close to the noise-free fit on the
    same features (its least-squares limit), and 4x the data halves the gap (1/sqrt(n))."""
    from learning.data import wrap_degrees

    sigma, test = 0.5, _random_traj(400, 9)
    Zt, _ = test.pairs()
    settings = dict(ridge=0.1, lattice_spacing=0.4, width=0.4, input_low=[0, 0, -180], input_high=[30, 30, 180])
    gap = {}
    for n in (1000, 4000):
        train = _random_traj(n, 8)
        noisy = train.states + np.random.default_rng(3).normal(size=train.states.shape) * sigma
        noisy[:, 2] = wrap_degrees(noisy[:, 2])
        Z = np.column_stack([train.inputs, noisy[:-1, 2]])
        dX = np.diff(noisy, axis=0)
        dX[:, 2] = wrap_degrees(dX[:, 2])
        fit_noisy = RLSDeterministicRegressor(**settings).fit(Z, dX)
        fit_clean = RLSDeterministicRegressor(**settings).fit(*train.pairs())
        gap[n] = np.sqrt(np.mean((fit_noisy.predict(Zt) - fit_clean.predict(Zt)) ** 2, axis=0))
    target_noise = np.sqrt(2) * sigma
    assert np.all(gap[4000] < 0.35 * target_noise), (gap, target_noise)
    assert np.all(gap[4000] < 0.7 * gap[1000]), gap          # 1/sqrt(4) = 0.5, with room for the ridge
