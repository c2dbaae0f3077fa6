"""Deterministic learning (eqs 3, 4, 9): convergence, the fast path equal to the literal dense
transcription, independence of a (the law is a normalised LMS), and the sklearn estimator."""
import numpy as np
import pytest
from sklearn.base import clone
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

from learning.deterministic import (DeterministicLearningRegressor, DLSettings, train_trajectories,
                                    train_trajectory, train_trajectory_dense)
from learning.normalization import fit_state_normalizer, paper_input_normalizer
from learning.rbf import RBFLattice

from toy_robot import orbit_inputs, simulate

COARSE = RBFLattice(-1.2, 1.2, 0.3)          # 9^3 nodes: quick tests of the recursion itself


def orbit_pairs(n_steps=200, phase=0.0, centre=15.0, amplitude=10.0):
    """Normalised inputs and increments (the paper's units) along a recurrent orbit."""
    traj = simulate(orbit_inputs(n_steps, phase, centre, amplitude))
    Z, dX = traj.pairs()
    return (paper_input_normalizer().transform(Z),
            fit_state_normalizer([traj]).transform_increment(dX))


def random_pairs(K, seed=0, lattice=COARSE):
    rng = np.random.default_rng(seed)
    Z = rng.uniform(lattice.low, lattice.high, (K, lattice.dim))
    dX = np.column_stack([np.sin(2 * Z[:, 0]) * np.cos(Z[:, 2]), Z[:, 1] ** 2, Z[:, 0] * Z[:, 1]])
    return Z, dX


def nlms_explicit(Z, dX, lattice, alpha, p, ts, passes):
    """Normalised LMS written out plainly (dense S), no identifier state at all."""
    S = lattice.activations(Z)
    W = np.zeros((lattice.n_nodes, dX.shape[1]))
    history = []
    for _ in range(passes):
        for k in range(len(Z)):
            err = ts * S[k] @ W - dX[k]
            W = W - alpha * p * np.outer(S[k], err) / (1 + p * S[k] @ S[k])
            history.append(W)
    return W, history


def test_weights_converge_along_a_recurrent_orbit_and_improve_with_passes():
    lattice = RBFLattice()
    Z, dX = orbit_pairs(200)
    errors = []
    for passes in (1, 10, 100):
        W = train_trajectory(Z, dX, lattice, DLSettings(passes=passes))
        errors.append(np.sqrt(np.mean((lattice.evaluate(W, Z) - dX) ** 2)))
    scale = np.sqrt(np.mean(dX ** 2))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.03 * scale


def test_fast_path_equals_the_literal_dense_equations_on_the_paper_lattice():
    lattice = RBFLattice()
    Z, dX = orbit_pairs(60)
    settings = DLSettings(passes=4)
    W_dense = train_trajectory_dense(Z, dX, lattice, settings)
    W_fast = train_trajectory(Z, dX, lattice, settings)
    assert np.abs(W_fast - W_dense).max() < 1e-6
    assert np.abs(W_dense).max() > 0.05              # not trivially equal


@pytest.mark.parametrize("window", [1, 37, 150])
def test_averaging_window_matches_the_dense_reference(window):
    Z, dX = random_pairs(50)
    settings = DLSettings(passes=3, average_window=window)
    W_fast, final = train_trajectory(Z, dX, COARSE, settings, return_final=True)
    W_dense, final_dense = train_trajectory_dense(Z, dX, COARSE, settings, return_final=True)
    assert np.abs(W_fast - W_dense).max() < 1e-6
    assert np.abs(final - final_dense).max() < 1e-6
    if window == 1:
        assert np.array_equal(W_fast, final) or np.abs(W_fast - final).max() < 1e-12
    with pytest.raises(ValueError, match="exceeds"):
        train_trajectory(Z, dX, COARSE, DLSettings(passes=3, average_window=151))


def test_e_minus_a_e_prev_is_the_a_priori_increment_error():
    """Run eqs 3-4 literally and check the identity at every update."""
    Z, dX = random_pairs(40, seed=3)
    S = COARSE.activations(Z)
    x = np.vstack([np.zeros((1, 3)), np.cumsum(dX, axis=0)])
    a, alpha, p, ts = 0.5, 1.5, 10.0, 1.0
    W = np.zeros((COARSE.n_nodes, 3))
    gaps = []
    for _ in range(2):
        xhat, e_prev = x[0].copy(), None
        for k in range(len(Z) + 1):
            e = xhat - x[k]
            if e_prev is not None:
                a_priori = ts * S[k - 1] @ W - dX[k - 1]
                gaps.append(np.abs((e - a * e_prev) - a_priori).max())
                W = W - alpha * p * np.outer(S[k - 1], e - a * e_prev) / (1 + p * S[k - 1] @ S[k - 1])
            if k < len(Z):
                xhat = x[k] + a * (xhat - x[k]) + ts * S[k] @ W
            e_prev = e
    assert len(gaps) == 2 * len(Z) and max(gaps) < 1e-12


@pytest.mark.parametrize("a", [0.5, -0.7, 0.95, 0.05])
def test_weights_do_not_depend_on_a_and_equal_an_explicit_nlms(a):
    Z, dX = random_pairs(60, seed=1)
    settings = DLSettings(a=a, passes=3, alpha=1.2, p=4.0, ts=0.5, average_window=1)
    W_dense = train_trajectory_dense(Z, dX, COARSE, settings)
    W_nlms, _ = nlms_explicit(Z, dX, COARSE, 1.2, 4.0, 0.5, 3)
    assert np.abs(W_dense - W_nlms).max() < 1e-10
    W_fast = train_trajectory(Z, dX, COARSE, settings)
    assert np.abs(W_fast - W_nlms).max() < 1e-6


def test_backends_task_splits_and_batching_agree():
    pairs = [random_pairs(80, seed=s) for s in range(3)]
    settings = DLSettings(passes=5)
    batched = train_trajectories(pairs, COARSE, settings)
    for (Z, dX), W in zip(pairs, batched):
        assert np.abs(train_trajectory(Z, dX, COARSE, settings, split_dims=True) - W).max() < 1e-12
        assert np.abs(train_trajectory(Z, dX, COARSE, settings, backend="numpy") - W).max() < 1e-12


def test_inputs_outside_the_lattice_excite_nothing_and_change_nothing():
    Z, dX = random_pairs(30, seed=5)
    Z_out = np.vstack([Z, np.full((5, 3), 9.0)])          # far outside: no unit within the cutoff
    dX_out = np.vstack([dX, np.ones((5, 3))])
    W_out = train_trajectory(Z_out, dX_out, COARSE, DLSettings(passes=2, average_window=70))
    dense = train_trajectory_dense(Z_out, dX_out, COARSE, DLSettings(passes=2, average_window=70))
    assert np.abs(W_out - dense).max() < 1e-6
    assert np.isfinite(W_out).all() and np.abs(W_out).max() > 0


def test_initial_weights_continue_a_run():
    Z, dX = random_pairs(50, seed=4)
    _, W2 = train_trajectory(Z, dX, COARSE, DLSettings(passes=2), return_final=True)
    _, W1 = train_trajectory(Z, dX, COARSE, DLSettings(passes=1), return_final=True)
    _, W11 = train_trajectory(Z, dX, COARSE, DLSettings(passes=1), W0=W1, return_final=True)
    assert np.abs(W11 - W2).max() < 1e-12


@pytest.mark.parametrize("bad", [dict(a=1.0), dict(a=0.0), dict(alpha=2.0), dict(p=0.0),
                                 dict(ts=0.0), dict(passes=0), dict(average_window=0),
                                 dict(cutoff=-1.0)])
def test_invalid_settings_are_rejected(bad):
    with pytest.raises(ValueError):
        DLSettings(**bad)


def test_invalid_training_data_is_rejected():
    Z, dX = random_pairs(10)
    with pytest.raises(ValueError, match="shape"):
        train_trajectory(Z[:, :2], dX, COARSE)
    with pytest.raises(ValueError, match="non-finite"):
        train_trajectory(Z, np.full_like(dX, np.nan), COARSE)
    with pytest.raises(ValueError, match="backend"):
        train_trajectory(Z, dX, COARSE, backend="cuda-magic")


def test_combining_two_trajectories_is_better_on_their_union_than_either_alone():
    low = simulate(orbit_inputs(150, centre=8.0, amplitude=5.0)).pairs()
    high = simulate(orbit_inputs(150, phase=1.0, centre=22.0, amplitude=5.0)).pairs()
    bounds = dict(input_low=[0, 0, -180], input_high=[30, 30, 180])
    Z_union = np.vstack([low[0], high[0]])
    dX_union = np.vstack([low[1], high[1]])

    def union_error(reg):
        return np.sqrt(np.mean((reg.predict(Z_union) - dX_union) ** 2))

    combined = DeterministicLearningRegressor(passes=60, **bounds).fit_trajectories([low, high])
    alone = [DeterministicLearningRegressor(passes=60, **bounds).fit(*d) for d in (low, high)]
    assert union_error(combined) < 0.5 * min(union_error(r) for r in alone)
    assert len(combined.weights_list_) == 2 and combined.excitation_.shape == (4913,)


def test_estimator_follows_sklearn_conventions():
    reg = DeterministicLearningRegressor(passes=7, lattice_spacing=0.3, width=0.25)
    params = reg.get_params()
    assert params["passes"] == 7 and params["a"] == 0.5 and params["combine"] == "max"
    twin = clone(reg)
    assert twin.get_params() == params and twin is not reg
    twin.set_params(passes=9, alpha=1.0)
    assert twin.passes == 9 and reg.passes == 7

    X, y = random_pairs(120, seed=2)
    X = X * 10 + 5                                    # physical units: normalised internally
    pipe = make_pipeline(FunctionTransformer(), clone(reg)).fit(X, y[:, 0])
    pred = pipe.predict(X)
    assert pred.shape == (120,)
    assert pipe.score(X, y[:, 0]) > 0.8
    full = clone(reg).fit(X, y)
    assert full.predict(X).shape == (120, 3)
    assert np.allclose(full.predict(X)[:, 0], pred, atol=1e-9)   # outputs are independent


def test_predict_before_fit_raises():
    from sklearn.exceptions import NotFittedError
    with pytest.raises(NotFittedError):
        DeterministicLearningRegressor().predict(np.zeros((1, 3)))


def test_kernel_is_float64_even_if_taichi_was_initialised_with_float32_first():
    """A simulator may initialise Taichi before learning does; learning must not re-init it."""
    import subprocess
    import sys
    code = (
        "import numpy as np, taichi as ti\n"
        "ti.init(arch=ti.cpu, default_fp=ti.f32, log_level=ti.ERROR)\n"
        "from taichi.lang import impl\n"
        "prog = impl.get_runtime().prog\n"
        "from learning.deterministic import train_trajectory, DLSettings\n"
        "from learning.rbf import RBFLattice\n"
        "L = RBFLattice(-1.2, 1.2, 0.3)\n"
        "rng = np.random.default_rng(0)\n"
        "Z, dX = rng.uniform(-1.2, 1.2, (40, 3)), rng.normal(size=(40, 3)) * 1e-3\n"
        "s = DLSettings(passes=3)\n"
        "fast = train_trajectory(Z, dX, L, s)\n"
        "ref = train_trajectory(Z, dX, L, s, backend='numpy')\n"
        "assert impl.get_runtime().prog is prog, 'learning re-initialised Taichi'\n"
        "print(np.abs(fast - ref).max() / np.abs(ref).max())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout.strip().splitlines()[-1]) < 1e-12      # f32 would give ~1e-7


def test_trajectories_of_different_lengths_keep_their_own_results():
    pairs = [random_pairs(k, seed=k) for k in (20, 90, 45)]
    settings = DLSettings(passes=3)
    for split in (False, True):
        batched = train_trajectories(pairs, COARSE, settings, split_dims=split)
        for (Z, dX), W in zip(pairs, batched):
            assert np.abs(train_trajectory_dense(Z, dX, COARSE, settings) - W).max() < 1e-6


def test_trajectories_must_agree_on_inputs_and_outputs():
    (Z1, d1), (Z2, d2) = random_pairs(30, seed=1), random_pairs(30, seed=2)
    reg = DeterministicLearningRegressor(passes=1, lattice_spacing=0.6, normalize=False)
    with pytest.raises(ValueError, match=r"trajectory 2 has X \(30, 2\) and y \(30, 3\); trajectory 1 has X \(30, 3\)"):
        reg.fit_trajectories([(Z1, d1), (Z2[:, :2], d2)])
    with pytest.raises(ValueError, match="Input X contains NaN"):
        reg.fit_trajectories([(Z1, d1), (np.full_like(Z2, np.nan), d2)])
