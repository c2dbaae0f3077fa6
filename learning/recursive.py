"""Deterministic learning at its least-squares limit: a recursive-least-squares identifier.

Same family as eqs 3-4 (:mod:`learning.deterministic`): the same identifier structure, the same
RBF lattice S(Z) and the same constant-weight model dx = Ts W^T S(Z); only the learning law
changes, from the normalised LMS of eq 4 to recursive least squares (RLS) with P[0] = I / ridge::

    g[k]      = P[k] S(Z[k]) / (1 + S(Z[k])^T P[k] S(Z[k]))
    W[k+1]    = W[k] + g[k] (dx[k] - Ts W[k]^T S(Z[k]))^T / Ts
    P[k+1]    = P[k] - g[k] S(Z[k])^T P[k]

After one pass over K pairs, W[K] is exactly the regularised least-squares solution
``(Ts^2 S^T S + ridge I)^-1 Ts S^T dX`` (the matrix-inversion lemma), which the NLMS law of eq 4
reaches only after many passes, and only along the excited directions. The recursion is
equivalent to its *information form*: accumulate ``A += S(Z[k]) S(Z[k])^T`` and
``b += S(Z[k]) dx[k]^T`` (sparse rank-1 updates, here in chunks of rows) and read the weights at
any step as ``W[k] = (Ts^2 A[k] + ridge I)^-1 Ts b[k]``. :class:`RecursiveLeastSquares` runs the
information form (cost per pair ~ nnz(S)^2, one N x N Cholesky per read-out: ~1 s for the paper's
4913 nodes); :func:`rls_covariance` is the literal covariance recursion (N^2 per pair, small
lattices: the reference of the tests).

Several trajectories: each identifier l carries its information matrix M_l = Ts^2 A_l + ridge I
(its excitation, resolved per direction of weight space, not per node) and its weights W_l. The
**information-weighted combination** ``W = (sum_l M_l)^-1 sum_l M_l W_l`` replaces eq 11's
per-node average of weights by excitation (:func:`combine_information`); it equals the
least-squares fit on all trajectories together with ridge ``L * ridge``, so a node excited by two
trajectories gets the weights that fit both, not the mean of two one-sided fits.

:class:`RLSDeterministicRegressor` is the estimator (scikit-learn conventions);
:class:`RLSDeterministicRegressorCV` chooses the RBF width eta (a multiple of the lattice
spacing) and the ridge on held-out blocks of steps of each training trajectory, then refits on
all steps.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .deterministic import RBFNetworkPredictor
from .rbf import RBFLattice

#: Rows accumulated per sparse update of the information form.
CHUNK_ROWS = 4096


def _features(lattice: RBFLattice, Zn, cutoff: float) -> sp.csr_matrix:
    indptr, indices, values = lattice.sparse_csr(Zn, cutoff)
    return sp.csr_matrix((values, indices, indptr), shape=(np.shape(Zn)[0], lattice.n_nodes))


class RecursiveLeastSquares:
    """The RLS identifier in information form, one network of p outputs over ``lattice``.

    Parameters
    ----------
    lattice : RBFLattice
    ridge : float
        P[0] = I / ridge (> 0): the regularisation of the least-squares limit.
    ts : float
        Sampling period Ts of dx = Ts W^T S(Z).
    cutoff : float
        Sparse activation radius in units of the width.

    Attributes
    ----------
    information : ndarray (N, N)
        A = sum_k S(Z[k]) S(Z[k])^T so far (accumulated sparse, made dense when read).
    moment : ndarray (N, p) or None
        b = sum_k S(Z[k]) dx[k]^T so far.
    n_pairs : int
    """

    def __init__(self, lattice: RBFLattice, ridge: float = 1e-3, ts: float = 1.0, cutoff: float = 4.0):
        if not ridge > 0:
            raise ValueError(f"ridge must be positive, got {ridge}")
        if not ts > 0:
            raise ValueError(f"Ts must be positive, got {ts}")
        self.lattice, self.ridge, self.ts, self.cutoff = lattice, float(ridge), float(ts), float(cutoff)
        self._information = sp.csr_matrix((lattice.n_nodes, lattice.n_nodes))
        self.moment = None
        self.n_pairs = 0

    def update(self, Zn, dX) -> "RecursiveLeastSquares":
        """Take the pairs (normalised Z (K, q), increments dX (K, p)) in order."""
        Zn = np.asarray(Zn, dtype=float)
        dX = np.asarray(dX, dtype=float)
        dX = dX[:, None] if dX.ndim == 1 else dX
        if Zn.ndim != 2 or Zn.shape[1] != self.lattice.dim or dX.shape[0] != Zn.shape[0]:
            raise ValueError(f"need Z (K, {self.lattice.dim}) and dX (K, p), got {Zn.shape} and {dX.shape}")
        if not (np.all(np.isfinite(Zn)) and np.all(np.isfinite(dX))):
            raise ValueError("training pairs contain non-finite values")
        if self.moment is None:
            self.moment = np.zeros((self.lattice.n_nodes, dX.shape[1]))
        elif dX.shape[1] != self.moment.shape[1]:
            raise ValueError(f"dX has {dX.shape[1]} outputs, the identifier {self.moment.shape[1]}")
        for s in range(0, Zn.shape[0], CHUNK_ROWS):
            S = _features(self.lattice, Zn[s:s + CHUNK_ROWS], self.cutoff)
            self._information = self._information + (S.T @ S)
            self.moment += np.asarray(S.T @ dX[s:s + CHUNK_ROWS])
        self.n_pairs += Zn.shape[0]
        return self

    @property
    def information(self) -> np.ndarray:
        return self._information.toarray()

    def information_matrix(self) -> np.ndarray:
        """M = Ts^2 A + ridge I: the inverse of the RLS covariance P after the pairs so far."""
        M = self.ts ** 2 * self.information
        M[np.diag_indices_from(M)] += self.ridge
        return M

    def weights(self) -> np.ndarray:
        """W = M^-1 Ts b, the RLS weights after the pairs so far (N, p)."""
        if self.moment is None:
            raise ValueError("no pairs given yet")
        return solve_information(self.information_matrix(), self.ts * self.moment)


def solve_information(M, rhs) -> np.ndarray:
    """Solve M W = rhs for a symmetric positive definite M (dense Cholesky)."""
    return sla.cho_solve(sla.cho_factor(M, check_finite=False), rhs, check_finite=False)


def rls_covariance(lattice: RBFLattice, Zn, dX, ridge: float = 1e-3, ts: float = 1.0, cutoff: float = 4.0,
                   W0=None, P0=None):
    """The literal covariance-form RLS recursion, one pair at a time (dense P; small lattices).

    Returns
    -------
    W : ndarray (N, p)
        Weights after the last pair.
    P : ndarray (N, N)
        Covariance after the last pair.
    """
    Zn = np.asarray(Zn, dtype=float)
    dX = np.asarray(dX, dtype=float)
    dX = dX[:, None] if dX.ndim == 1 else dX
    N = lattice.n_nodes
    W = np.zeros((N, dX.shape[1])) if W0 is None else np.array(W0, dtype=float)
    P = np.eye(N) / ridge if P0 is None else np.array(P0, dtype=float)
    S = _features(lattice, Zn, cutoff).toarray()
    for k in range(Zn.shape[0]):
        phi = ts * S[k]
        Pphi = P @ phi
        gain = Pphi / (1.0 + phi @ Pphi)
        W += np.outer(gain, dX[k] - phi @ W)
        P -= np.outer(gain, Pphi)
    return W, P


def combine_information(weights_list, information_list) -> np.ndarray:
    """Information-weighted combination ``(sum_l M_l)^-1 sum_l M_l W_l`` of per-trajectory weights.

    Parameters
    ----------
    weights_list : sequence of ndarray (N, p)
    information_list : sequence of ndarray (N, N)
        Symmetric positive definite M_l (:meth:`RecursiveLeastSquares.information_matrix`).
    """
    if len(weights_list) != len(information_list) or not weights_list:
        raise ValueError(f"need one information matrix per weight set, got {len(weights_list)} and "
                         f"{len(information_list)}")
    M = np.sum(information_list, axis=0)
    rhs = sum(Ml @ np.asarray(Wl, dtype=float) for Ml, Wl in zip(information_list, weights_list))
    return solve_information(M, rhs)


# ------------------------------------------------------------------------------------------------
try:  # scikit-learn conventions without requiring it at import time
    from sklearn.base import BaseEstimator, RegressorMixin
except ImportError:  # pragma: no cover
    BaseEstimator, RegressorMixin = object, object


class RLSDeterministicRegressor(RBFNetworkPredictor, RegressorMixin, BaseEstimator):
    """Deterministic learning with the RLS law and the information-weighted combination.

    ``fit(X, y)`` treats the rows as ONE trajectory; :meth:`fit_trajectories` runs one identifier
    per trajectory and combines them with :func:`combine_information` (the joint least-squares
    fit). Inputs are normalised to the lattice box like :class:`DeterministicLearningRegressor`'s.

    Parameters
    ----------
    ridge : float
        P[0] = I / ridge per identifier.
    ts : float
        Sampling period Ts.
    cutoff : float
        Sparse activation radius (units of the width).
    lattice_low, lattice_high, lattice_spacing, width
        The RBF lattice; default the paper's 17^3 nodes, width = spacing.
    normalize : bool
    input_low, input_high : array-like, optional
        Fixed physical bounds of X for the normalisation (default: fitted min/max).

    Attributes
    ----------
    weights_ : ndarray (N, p)
    lattice_, normalizer_, n_features_in_, n_outputs_
    n_trajectories_ : int

    Notes
    -----
    The combination is computed from the summed statistics (one N x N matrix in memory, not one
    per trajectory): ``sum_l M_l = Ts^2 sum_l A_l + L ridge I`` and ``sum_l M_l W_l = Ts sum_l b_l``,
    which is :func:`combine_information` of the per-trajectory identifiers exactly.
    """

    def __init__(self, ridge=1e-3, ts=1.0, cutoff=4.0, lattice_low=-1.2, lattice_high=1.2,
                 lattice_spacing=0.15, width=None, normalize=True, input_low=None, input_high=None):
        self.ridge = ridge
        self.ts = ts
        self.cutoff = cutoff
        self.lattice_low = lattice_low
        self.lattice_high = lattice_high
        self.lattice_spacing = lattice_spacing
        self.width = width
        self.normalize = normalize
        self.input_low = input_low
        self.input_high = input_high

    def __sklearn_tags__(self):
        from ._sklearn import set_regressor_tags

        return set_regressor_tags(super().__sklearn_tags__(), multi_output=True, poor_score=True)

    def _more_tags(self):  # scikit-learn < 1.6
        return {"multioutput": True, "poor_score": True}

    def _validated(self, trajectories):
        from ._sklearn import check_X_y, validate_data

        data = []
        for i, (X, y) in enumerate(trajectories):
            if i == 0:
                X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
            else:
                X, y = check_X_y(X, y, multi_output=True, y_numeric=True, dtype=np.float64)
                if X.shape[1] != data[0][0].shape[1] or y.shape[1:] != data[0][1].shape[1:]:
                    raise ValueError(f"trajectory {i + 1} has X {X.shape} and y {y.shape}; trajectory 1 "
                                     f"has X {data[0][0].shape} and y {data[0][1].shape}")
            data.append((X, y))
        if not data:
            raise ValueError("no trajectories given")
        return data

    def _setup(self, X_all, width=None):
        from .normalization import Normalizer

        self.lattice_ = RBFLattice(self.lattice_low, self.lattice_high, self.lattice_spacing,
                                   self.width if width is None else width, dim=X_all.shape[1])
        if self.normalize:
            rng = (float(np.min(self.lattice_.low)), float(np.max(self.lattice_.high)))
            self.normalizer_ = Normalizer(rng, self.input_low, self.input_high).fit(X_all)
        else:
            self.normalizer_ = None
        self.n_features_in_ = X_all.shape[1]

    def fit(self, X, y):
        """Learn from one trajectory: X (K, q) inputs Z, y (K,) or (K, p) increments."""
        return self.fit_trajectories([(X, y)])

    def fit_trajectories(self, trajectories):
        """One RLS identifier per trajectory (one pass each), combined by information."""
        if not self.ridge > 0:
            raise ValueError(f"ridge must be positive, got {self.ridge}")
        data = self._validated(trajectories)
        self._y_1d = data[0][1].ndim == 1
        self._setup(np.concatenate([X for X, _ in data]))
        self._fit_normalised([(self._norm(X), y) for X, y in data], float(self.ridge))
        return self

    def _fit_normalised(self, normed, ridge):
        joint = RecursiveLeastSquares(self.lattice_, len(normed) * ridge, self.ts, self.cutoff)
        for Zn, y in normed:
            joint.update(Zn, y)
        self.weights_ = joint.weights()
        self.n_trajectories_ = len(normed)
        self.n_outputs_ = self.weights_.shape[1]

    def to_model(self, state_normalizer=None):
        """The fitted network as a :class:`~learning.model.DynamicsModel` (see the DL regressor's)."""
        from .model import DynamicsModel

        if not hasattr(self, "weights_"):
            raise RuntimeError("fit the regressor before converting it to a model")
        settings = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.get_params().items()}
        settings["learning_law"] = "rls"
        for key in ("width_", "ridge_", "validation_errors_"):
            if hasattr(self, key):
                settings[key] = getattr(self, key)
        return DynamicsModel(self.lattice_, self.weights_, self.normalizer_, state_normalizer,
                             self.ts, self.cutoff, settings)


def validation_split(n_steps: int, fraction: float, block: int) -> np.ndarray:
    """Boolean mask of held-out steps: every m-th block of ``block`` consecutive steps (m = 1/fraction).

    Whole blocks are held out because consecutive steps are correlated; a trajectory shorter than
    two blocks holds out its last ``fraction`` of steps.
    """
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"validation fraction must be in (0, 1), got {fraction}")
    if block < 1:
        raise ValueError(f"validation block must be >= 1 step, got {block}")
    held = np.zeros(n_steps, bool)
    every = max(2, int(round(1.0 / fraction)))
    if n_steps >= 2 * block:
        blocks = np.arange(n_steps) // block
        held = blocks % every == every - 1
    if not held.any() and n_steps >= 2:
        held[-max(1, int(round(fraction * n_steps))):] = True
    return held


class RLSDeterministicRegressorCV(RLSDeterministicRegressor):
    """:class:`RLSDeterministicRegressor` with eta and the ridge chosen on held-out steps.

    For every width ``eta = factor * lattice_spacing`` (``eta_factors``) and every ``ridges``
    value, the identifiers are fitted on the training steps of each trajectory and scored on its
    held-out blocks (:func:`validation_split`); the score is the mean over outputs of the
    held-out RMSE divided by the held-out targets' standard deviation. The best pair is refitted
    on all steps. One information matrix per width, one Cholesky per (width, ridge).

    Parameters
    ----------
    eta_factors : sequence of float
        Candidate widths in units of the lattice spacing.
    ridges : sequence of float
        Candidate ridges.
    validation_fraction : float
        Fraction of each trajectory's steps held out.
    validation_block : int
        Consecutive steps per held-out block.
    ts, cutoff, lattice_low, lattice_high, lattice_spacing, normalize, input_low, input_high
        As for :class:`RLSDeterministicRegressor`.

    Attributes
    ----------
    width_, ridge_ : float
        The chosen width (normalised units) and ridge.
    validation_errors_ : list of dict
        ``{"eta_factor", "ridge", "score"}`` for every candidate.
    """

    def __init__(self, eta_factors=(1.0, 1.5, 2.0), ridges=(1e-3, 1e-2, 1e-1, 1.0), validation_fraction=0.2,
                 validation_block=20, ts=1.0, cutoff=3.0, lattice_low=-1.2, lattice_high=1.2,
                 lattice_spacing=0.15, normalize=True, input_low=None, input_high=None):
        self.eta_factors = eta_factors
        self.ridges = ridges
        self.validation_fraction = validation_fraction
        self.validation_block = validation_block
        self.ts = ts
        self.cutoff = cutoff
        self.lattice_low = lattice_low
        self.lattice_high = lattice_high
        self.lattice_spacing = lattice_spacing
        self.normalize = normalize
        self.input_low = input_low
        self.input_high = input_high

    def fit_trajectories(self, trajectories):
        factors = [float(f) for f in np.atleast_1d(self.eta_factors)]
        ridges = [float(r) for r in np.atleast_1d(self.ridges)]
        if not factors or min(factors) <= 0 or not ridges or min(ridges) <= 0:
            raise ValueError(f"eta_factors and ridges must be non-empty and positive, got {factors}, {ridges}")
        data = self._validated(trajectories)
        self._y_1d = data[0][1].ndim == 1
        X_all = np.concatenate([X for X, _ in data])
        spacing = float(np.min(np.atleast_1d(self.lattice_spacing)))
        masks = [validation_split(X.shape[0], self.validation_fraction, int(self.validation_block)) for X, _ in data]
        results = []
        for factor in factors:
            self._setup(X_all, width=factor * spacing)
            normed = [(self._norm(X), y.reshape(len(y), -1)) for X, y in data]
            fit_rows = [(Zn[~m], y[~m]) for (Zn, y), m in zip(normed, masks) if (~m).any()]
            held_Z = np.concatenate([Zn[m] for (Zn, _), m in zip(normed, masks)])
            held_y = np.concatenate([y[m] for (_, y), m in zip(normed, masks)])
            if held_Z.shape[0] == 0 or not fit_rows:
                raise ValueError(f"n_samples = {X_all.shape[0]}: too few steps to hold out a validation set")
            joint = RecursiveLeastSquares(self.lattice_, 1.0, self.ts, self.cutoff)
            for Zn, y in fit_rows:
                joint.update(Zn, y)
            A, b = self.ts ** 2 * joint.information, self.ts * joint.moment
            S_held = _features(self.lattice_, held_Z, self.cutoff)
            scale = np.maximum(np.std(held_y, axis=0), 1e-12)
            for ridge in ridges:
                M = A.copy()
                M[np.diag_indices_from(M)] += len(fit_rows) * ridge   # the combination's ridge
                W = solve_information(M, b)
                rmse = np.sqrt(np.mean((self.ts * (S_held @ W) - held_y) ** 2, axis=0))
                results.append({"eta_factor": factor, "ridge": ridge, "score": float(np.mean(rmse / scale))})
        best = min(results, key=lambda r: r["score"])
        self.validation_errors_ = results
        self.ridge_ = best["ridge"]
        self.width_ = best["eta_factor"] * spacing
        self._setup(X_all, width=self.width_)
        self._fit_normalised([(self._norm(X), y) for X, y in data], self.ridge_)
        return self
