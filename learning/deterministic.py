"""Discrete-time deterministic learning (paper eqs 3, 4 and 9).

Identifier and learning law, one independent copy per state dimension::

    xhat[k+1] = x[k] + a (xhat[k] - x[k]) + Ts What[k+1]^T S(Z[k])                       (3)
    What[k+1] = What[k] - alpha P (e[k] - a e[k-1]) S(Z[k-1]) / (1 + lmax(P) S^T S)      (4)

with e[k] = xhat[k] - x[k], P = p I (so lmax(P) = p), defaults a = 0.5, alpha = 1.5, p = 10,
Ts = 1 and 300 passes over the trajectory; the identifier restarts (xhat[0] = x[0]) at the start
of every pass while the weights carry over. The averaged weights of eq 9 are the mean of What over
the last ``average_window`` updates (default: the last pass).

Subtracting a*e[k-1] from e[k] = a e[k-1] + Ts What[k]^T S(Z[k-1]) - (x[k] - x[k-1]) gives

    e[k] - a e[k-1] = Ts What[k]^T S(Z[k-1]) - dx[k-1],

the a-priori error of the increment prediction. So the law is a normalised LMS on the pairs
(S(Z[k]), dx[k]) and the learned weights do not depend on ``a`` (nor on xhat[0]). The fast path
(:func:`train_trajectories`) runs that recursion with the sparse S(Z[k]) computed once per
trajectory (it is the same in every pass) in a compiled Taichi loop, one task per trajectory (or per
trajectory x state dimension when there are fewer trajectories than threads), in parallel.
:func:`train_trajectory_dense` is the literal, dense NumPy transcription of eqs 3-4 (the reference).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, asdict

import numpy as np

from .rbf import RBFLattice


@dataclass(frozen=True)
class DLSettings:
    """Settings of the learning law (paper VI-B defaults).

    Attributes
    ----------
    a : float
        Identifier pole, 0 < |a| < 1 (has no effect on the weights, see module docstring).
    alpha : float
        Learning gain, 0 < alpha < 2.
    p : float
        P = p I, so lambda_max(P) = p.
    ts : float
        Sampling period Ts (1: the system is discretised by steps).
    passes : int
        Repetitions of each trajectory.
    average_window : int or None
        Number of final updates averaged in eq 9; None = the last pass (K updates).
    cutoff : float
        Sparse activation radius in units of the RBF width.
    """

    a: float = 0.5
    alpha: float = 1.5
    p: float = 10.0
    ts: float = 1.0
    passes: int = 300
    average_window: int | None = None
    cutoff: float = 4.0

    def __post_init__(self):
        if not 0 < abs(self.a) < 1:
            raise ValueError(f"a must satisfy 0 < |a| < 1, got {self.a}")
        if not 0 < self.alpha < 2:
            raise ValueError(f"alpha must be in (0, 2), got {self.alpha}")
        if not self.p > 0:
            raise ValueError(f"P = p I must be positive definite, got p = {self.p}")
        if not self.ts > 0:
            raise ValueError(f"Ts must be positive, got {self.ts}")
        if int(self.passes) != self.passes or self.passes < 1:
            raise ValueError(f"passes must be a positive integer, got {self.passes}")
        if self.average_window is not None and (int(self.average_window) != self.average_window
                                                or self.average_window < 1):
            raise ValueError(f"average_window must be a positive integer or None, got {self.average_window}")
        if not self.cutoff > 0:
            raise ValueError(f"cutoff must be positive, got {self.cutoff}")

    def window(self, n_steps: int) -> int:
        """Number of averaged updates for a trajectory of ``n_steps`` pairs."""
        total = self.passes * n_steps
        w = n_steps if self.average_window is None else int(self.average_window)
        if w > total:
            raise ValueError(f"average_window {w} exceeds the {total} updates "
                             f"({self.passes} passes x {n_steps} steps)")
        return w

    def to_dict(self) -> dict:
        return asdict(self)


def _check_pairs(Z, dX, lattice):
    Z = np.asarray(Z, dtype=float)
    dX = np.asarray(dX, dtype=float)
    if dX.ndim == 1:
        dX = dX[:, None]
    if Z.ndim != 2 or Z.shape[1] != lattice.dim:
        raise ValueError(f"Z must have shape (K, {lattice.dim}), got {Z.shape}")
    if dX.ndim != 2 or dX.shape[0] != Z.shape[0]:
        raise ValueError(f"dX must have shape (K, p) with K = {Z.shape[0]}, got {dX.shape}")
    if Z.shape[0] < 1:
        raise ValueError("a trajectory needs at least one (Z, dX) pair")
    if not (np.all(np.isfinite(Z)) and np.all(np.isfinite(dX))):
        raise ValueError("training pairs contain non-finite values")
    return Z, dX


def _threads() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def train_trajectories(pairs, lattice: RBFLattice | None = None, settings: DLSettings | None = None,
                       W0=None, return_final: bool = False, backend: str = "taichi",
                       split_dims: bool | None = None):
    """Train one independent network per trajectory; the fast path.

    Parameters
    ----------
    pairs : sequence of (Z, dX)
        Normalised inputs Z (K_l, q) and increments dX (K_l, p) per trajectory.
    lattice : RBFLattice
        Default: the paper's 17^3 lattice.
    settings : DLSettings
    W0 : array-like, shape (N, p), or a sequence of them, optional
        Initial weights (default zero): one array for every trajectory, or one per trajectory
        (e.g. the final weights of an earlier call: P passes then Q more from those weights give
        exactly the weights of P + Q passes).
    return_final : bool
        Also return the last weights What (not averaged).
    backend : {"taichi", "numpy"}
        ``"numpy"`` runs the same sparse recursion step by step in Python (slow; no Taichi).
    split_dims : bool, optional
        One task per (trajectory, state dimension) instead of per trajectory; default: when
        there are fewer trajectories than CPU threads.

    Returns
    -------
    list of ndarray (N, p)
        Averaged weights W-bar (eq 9) per trajectory (and the final weights if ``return_final``).
    """
    lattice = lattice or RBFLattice()
    settings = settings or DLSettings()
    pairs = [_check_pairs(Z, dX, lattice) for Z, dX in pairs]
    if not pairs:
        raise ValueError("no trajectories to train on")
    p = pairs[0][1].shape[1]
    if any(dX.shape[1] != p for _, dX in pairs):
        raise ValueError("all trajectories must have the same number of outputs")
    N = lattice.n_nodes
    if W0 is None:
        W0s = [np.zeros((N, p))] * len(pairs)
    elif isinstance(W0, (list, tuple)):
        if len(W0) != len(pairs):
            raise ValueError(f"got {len(W0)} initial weight sets for {len(pairs)} trajectories")
        W0s = [np.asarray(w, dtype=float).reshape(N, p) for w in W0]
    else:
        W0s = [np.asarray(W0, dtype=float).reshape(N, p)] * len(pairs)

    csr = _sparse_all(lattice, [Z for Z, _ in pairs], settings.cutoff)
    gains = []
    for indptr, _, values in csr:
        rows = np.repeat(np.arange(indptr.size - 1), np.diff(indptr))
        ss = np.bincount(rows, weights=values ** 2, minlength=indptr.size - 1)   # S^T S per row
        gains.append(settings.alpha * settings.p / (1.0 + settings.p * ss))

    if backend == "numpy":
        out = [_nlms_numpy(c, g, dX, w0, settings) for c, g, (_, dX), w0 in zip(csr, gains, pairs, W0s)]
    elif backend == "taichi":
        out = _nlms_taichi(csr, gains, [dX for _, dX in pairs], W0s, settings, split_dims)
    else:
        raise ValueError(f"unknown backend {backend!r}; expected 'taichi' or 'numpy'")
    if return_final:
        return [wbar for wbar, _ in out], [w for _, w in out]
    return [wbar for wbar, _ in out]


def _sparse_all(lattice, Zs, cutoff):
    """Sparse S(Z) of every trajectory; threads overlap (NumPy releases the GIL in its loops)."""
    if len(Zs) == 1:
        return [lattice.sparse_csr(Zs[0], cutoff)]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(len(Zs), _threads())) as pool:
        return list(pool.map(lambda Z: lattice.sparse_csr(Z, cutoff), Zs))


def _nlms_taichi(csr, gains, targets, W0s, settings, split_dims):
    from ._kernels import run_nlms

    L, N, p = len(csr), W0s[0].shape[0], W0s[0].shape[1]
    rows = np.array([t.shape[0] for t in targets], dtype=np.int64)
    row0 = np.concatenate([[0], np.cumsum(rows)[:-1]]).astype(np.int64)
    nnz0 = np.concatenate([[0], np.cumsum([c[1].size for c in csr])[:-1]])
    indptr = np.concatenate([c[0][:-1] + off for c, off in zip(csr, nnz0)] + [[nnz0[-1] + csr[-1][1].size]])
    indices = np.concatenate([c[1] for c in csr])
    values = np.concatenate([c[2] for c in csr])
    row_gain = np.concatenate(gains)
    Y = np.concatenate(targets)
    if split_dims is None:
        split_dims = L < _threads() and p > 1
    block = 1 if split_dims else p
    n_blocks = p // block
    task_traj = np.repeat(np.arange(L), n_blocks)
    task_col = np.tile(np.arange(0, p, block), L).astype(np.int64)
    longest_first = np.argsort(-rows[task_traj], kind="stable")      # balances the threads
    task_traj, task_col = task_traj[longest_first], task_col[longest_first]
    task_rows = rows[task_traj]
    windows = np.array([settings.window(int(k)) for k in rows], dtype=np.int64)[task_traj]
    avg_start = settings.passes * task_rows - windows
    W = np.empty((L * n_blocks, N, block))
    for t, (l, c) in enumerate(zip(task_traj, task_col)):
        W[t] = W0s[l][:, c:c + block]
    Wsum = run_nlms(indptr, indices, values, row_gain, Y, row0[task_traj], task_rows, task_col,
                    avg_start, W, settings.ts, settings.passes, block)
    out = []
    for l in range(L):
        tasks = np.flatnonzero(task_traj == l)
        tasks = tasks[np.argsort(task_col[tasks])]
        w = np.concatenate([W[t] for t in tasks], axis=1)
        wbar = np.concatenate([Wsum[t] for t in tasks], axis=1) / windows[tasks[0]]
        out.append((wbar, w))
    return out


def _nlms_numpy(csr, gain, dX, W0, settings):
    indptr, indices, values = csr
    K = dX.shape[0]
    total = settings.passes * K
    window = settings.window(K)
    W = W0.copy()
    Wsum = np.zeros_like(W)
    for t in range(total):
        if t == total - window:
            Wsum = W * window
        k = t % K
        sl = slice(indptr[k], indptr[k + 1])
        j, v = indices[sl], values[sl]
        step = -gain[k] * (settings.ts * (v @ W[j]) - dX[k])
        delta = np.outer(v, step)
        W[j] += delta
        if t >= total - window:
            Wsum[j] += delta * (total - t)
    return Wsum / window, W


def train_trajectory(Z, dX, lattice: RBFLattice | None = None, settings: DLSettings | None = None,
                     **kwargs) -> np.ndarray:
    """Averaged weights W-bar (N, p) (eq 9) learned from one trajectory's normalised pairs.

    See :func:`train_trajectories` for the parameters.
    """
    res = train_trajectories([(Z, dX)], lattice, settings, **kwargs)
    if kwargs.get("return_final"):
        return res[0][0], res[1][0]
    return res[0]


def train_trajectory_dense(Z, dX, lattice: RBFLattice | None = None,
                           settings: DLSettings | None = None, return_final: bool = False):
    """Literal dense transcription of eqs 3, 4 and 9 (the reference; ~N*p flops per update).

    Runs the identifier xhat and its error e explicitly (with ``settings.a``), on dense S(Z).
    ``dX`` are the increments x[k+1] - x[k], so the states are rebuilt as x[0] = 0 plus their
    cumulative sum (the law depends only on differences).
    """
    lattice = lattice or RBFLattice()
    settings = settings or DLSettings()
    Z, dX = _check_pairs(Z, dX, lattice)
    K, p = dX.shape
    x = np.vstack([np.zeros((1, p)), np.cumsum(dX, axis=0)])
    S = lattice.activations(Z)                                  # (K, N) dense
    a, ts, P = settings.a, settings.ts, settings.p
    norm = 1.0 + P * np.einsum("kn,kn->k", S, S)
    W = np.zeros((lattice.n_nodes, p))
    total, window = settings.passes * K, settings.window(K)
    Wsum = np.zeros_like(W)
    t = 0
    for _ in range(settings.passes):
        xhat = x[0].copy()                                      # restart: e[0] = 0
        e_prev = None
        for k in range(K + 1):
            e = xhat - x[k]
            if e_prev is not None:                              # eq 4, uses S(Z[k-1])
                W = W - settings.alpha * P * np.outer(S[k - 1], e - a * e_prev) / norm[k - 1]
                if t >= total - window:
                    Wsum += W
                t += 1
            if k < K:                                           # eq 3 with What[k+1]
                xhat = x[k] + a * (xhat - x[k]) + ts * (S[k] @ W)
            e_prev = e
    Wbar = Wsum / window
    return (Wbar, W) if return_final else Wbar


try:  # scikit-learn conventions without requiring it at import time
    from sklearn.base import BaseEstimator, RegressorMixin
except ImportError:  # pragma: no cover
    BaseEstimator, RegressorMixin = object, object


class RBFNetworkPredictor:
    """What every fitted RBF network regressor shares: normalise Z, then predict Ts W^T S(Z).

    Needs ``lattice_``, ``weights_``, ``normalizer_`` (or None), ``ts``, ``cutoff`` and ``_y_1d``.
    """

    def _norm(self, X):
        return X if self.normalizer_ is None else self.normalizer_.transform(X)

    def predict(self, X):
        """One-step increments Ts W^T S(X), shape (n,) or (n, p) like the training y."""
        from ._sklearn import check_is_fitted, validate_data

        check_is_fitted(self, "weights_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        out = self.ts * self.lattice_.evaluate(self.weights_, self._norm(X), self.cutoff)
        return out[:, 0] if self._y_1d else out


class DeterministicLearningRegressor(RBFNetworkPredictor, RegressorMixin, BaseEstimator):
    """Deterministic learning (eqs 3, 4, 9, 11) with scikit-learn's estimator conventions.

    ``fit(X, y)`` treats the rows of X (inputs Z) and y (increments dx) as ONE trajectory, in the
    given order; :meth:`fit_trajectories` trains one network per trajectory and combines them with
    eq 11. X is normalised to the lattice box by a fitted :class:`~learning.normalization.Normalizer`
    (or fixed bounds ``input_low``/``input_high``) unless ``normalize=False``. The targets are used
    as given: the law is linear in them, so scaling y only scales the weights.

    Parameters
    ----------
    a, alpha, p, ts, passes, average_window, cutoff
        See :class:`DLSettings`.
    lattice_low, lattice_high, lattice_spacing, width
        The RBF lattice (:class:`~learning.rbf.RBFLattice`); default the paper's 17^3 nodes.
    normalize : bool
        Normalise X to ``[lattice_low, lattice_high]``.
    input_low, input_high : array-like, optional
        Fixed physical bounds of X for the normalisation (default: fitted min/max).
    combine : {"max", "sum"}
        Excitation statistic of eq 11 in :meth:`fit_trajectories`.
    backend : {"taichi", "numpy"}

    Attributes
    ----------
    n_features_in_ : int
        Number of inputs q seen in fit.
    weights_ : ndarray (N, p)
    lattice_ : RBFLattice
    normalizer_ : Normalizer or None
    excitation_ : ndarray (N,)
        Node excitation (max activation) over all training data.
    weights_list_, excitations_list_ : lists
        Per-trajectory results of :meth:`fit_trajectories`.

    Notes
    -----
    The estimator passes scikit-learn's ``check_estimator`` (see
    ``tests/learning/test_sklearn_conventions.py``) with two declared properties, no skipped
    check: its tags say it is multi-output (y may be (K, p)) and ``poor_score``, because a
    Gaussian lattice over the checks' 10 generic inputs must be so coarse (2 nodes per axis to
    stay within :data:`learning.rbf.MAX_NODES`) that their R^2 > 0.5 threshold means nothing
    for it. Inputs are validated as scikit-learn does (finite, real, dense, 2-D, the fitted
    feature count at predict time); ``predict`` before ``fit`` raises ``NotFittedError``.
    """

    def __init__(self, a=0.5, alpha=1.5, p=10.0, ts=1.0, passes=300, average_window=None,
                 cutoff=4.0, lattice_low=-1.2, lattice_high=1.2, lattice_spacing=0.15, width=None,
                 normalize=True, input_low=None, input_high=None, combine="max", backend="taichi"):
        self.a = a
        self.alpha = alpha
        self.p = p
        self.ts = ts
        self.passes = passes
        self.average_window = average_window
        self.cutoff = cutoff
        self.lattice_low = lattice_low
        self.lattice_high = lattice_high
        self.lattice_spacing = lattice_spacing
        self.width = width
        self.normalize = normalize
        self.input_low = input_low
        self.input_high = input_high
        self.combine = combine
        self.backend = backend

    def _settings(self) -> DLSettings:
        return DLSettings(self.a, self.alpha, self.p, self.ts, self.passes, self.average_window,
                          self.cutoff)

    def _setup(self, X_all):
        dim = X_all.shape[1]
        self.lattice_ = RBFLattice(self.lattice_low, self.lattice_high, self.lattice_spacing,
                                   self.width, dim=dim)
        if self.normalize:
            from .normalization import Normalizer
            rng = (float(np.min(self.lattice_.low)), float(np.max(self.lattice_.high)))
            self.normalizer_ = Normalizer(rng, self.input_low, self.input_high).fit(X_all)
        else:
            self.normalizer_ = None
        self.n_features_in_ = dim

    def __sklearn_tags__(self):
        from ._sklearn import set_regressor_tags

        return set_regressor_tags(super().__sklearn_tags__(), multi_output=True, poor_score=True)

    def _more_tags(self):  # scikit-learn < 1.6
        return {"multioutput": True, "poor_score": True}

    def fit(self, X, y):
        """Learn from one trajectory: X (K, q) inputs Z, y (K,) or (K, p) increments."""
        return self.fit_trajectories([(X, y)])

    def fit_trajectories(self, trajectories):
        """Learn one network per trajectory and combine them (eq 11).

        Parameters
        ----------
        trajectories : sequence of (X, y)
            Per trajectory: inputs (K_l, q) and increments (K_l,) or (K_l, p), physical units.
            All trajectories must have the same q and p.
        """
        from ._sklearn import check_X_y, validate_data
        from .combination import combine_weights, trajectory_excitation

        if self.combine not in ("max", "sum"):
            raise ValueError(f"combine must be 'max' or 'sum', got {self.combine!r}")
        data = []
        for i, (X, y) in enumerate(trajectories):
            if i == 0:   # sets n_features_in_ (and feature_names_in_ for a DataFrame)
                X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
            else:
                X, y = check_X_y(X, y, multi_output=True, y_numeric=True, dtype=np.float64)
                if X.shape[1] != data[0][0].shape[1] or y.shape[1:] != data[0][1].shape[1:]:
                    raise ValueError(f"trajectory {i + 1} has X {X.shape} and y {y.shape}; trajectory 1 "
                                     f"has X {data[0][0].shape} and y {data[0][1].shape}")
            data.append((X, y))
        if not data:
            raise ValueError("no trajectories given")
        self._y_1d = data[0][1].ndim == 1
        self._setup(np.concatenate([X for X, _ in data]))
        normed = [(self._norm(X), y) for X, y in data]
        settings = self._settings()
        self.weights_list_ = train_trajectories(normed, self.lattice_, settings, backend=self.backend)
        self.excitations_list_ = [trajectory_excitation(self.lattice_, Zn, settings.cutoff)
                                  for Zn, _ in normed]
        if len(normed) == 1:
            self.weights_ = self.weights_list_[0]
        else:
            self.weights_ = combine_weights(self.weights_list_, self.excitations_list_, self.combine)
        self.excitation_ = np.max([k["max"] for k in self.excitations_list_], axis=0)
        self.n_outputs_ = self.weights_.shape[1]
        return self

    def to_model(self, state_normalizer=None):
        """The fitted network as a :class:`~learning.model.DynamicsModel` (for rollout/save).

        Parameters
        ----------
        state_normalizer : Normalizer, optional
            Give it when the training targets y were increments normalised by it
            (``state_normalizer.transform_increment``); the model then predicts physical
            increments. Without it the model's increments are in the units of y.
        """
        from .model import DynamicsModel

        if not hasattr(self, "weights_"):
            raise RuntimeError("fit the regressor before converting it to a model")
        return DynamicsModel(self.lattice_, self.weights_, self.normalizer_, state_normalizer,
                             self.ts, self.cutoff, self.get_params())
