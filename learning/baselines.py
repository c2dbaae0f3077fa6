"""The paper's five Matlab baselines mapped to scikit-learn, plus ridge on the RBF features.

===============  =========================================================================
name             model (one per output state, as Matlab's fit* functions are single-output)
===============  =========================================================================
tree             ``fitrtree`` defaults: ``DecisionTreeRegressor(min_samples_split=10)``
tree_ensemble    ``fitrensemble`` (LSBoost, 100 cycles, learn rate 1, MaxNumSplits 10,
                 MinLeafSize 5): ``GradientBoostingRegressor(n_estimators=100,
                 learning_rate=1.0, max_leaf_nodes=11, min_samples_leaf=5)``
gpr              ``fitrgp``: constant x squared-exponential + white noise, normalised targets,
                 fitted on at most 2000 points (Matlab uses a subset for large data too)
svr_rbf          ``fitrsvm`` with a Gaussian kernel, KernelScale 1 (gamma = 1), C = IQR(y)/1.349,
                 epsilon = IQR(y)/13.49 (Matlab's defaults from the targets' interquartile range)
svr_linear       the same with a linear kernel
ridge_rbf        ridge regression on the same 17^3 Gaussian RBF features as DL (what DL's
                 normalised LMS converges to as the regularisation goes to zero)
===============  =========================================================================

Inputs are expected normalised (as in the paper, to [-1.2, 1.2]); all estimators follow
scikit-learn's conventions (``fit``, ``predict``, ``get_params``, ``set_params``, ``clone``) and
pass its ``check_estimator`` (``tests/learning/test_sklearn_conventions.py``): parameters are
only stored by ``__init__``, inputs are validated as scikit-learn does, ``predict`` before
``fit`` raises ``NotFittedError``.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.linalg as sla
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.ensemble import GradientBoostingRegressor
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from sklearn.multioutput import MultiOutputRegressor
from sklearn.svm import SVR
from sklearn.tree import DecisionTreeRegressor

from ._sklearn import check_is_fitted, set_regressor_tags, validate_data
from .errors import LatticeSizeError
from .normalization import Normalizer
from .rbf import RBFLattice, _bytes

from .names import BASELINE_NAMES  # noqa: E402,F401 (the one definition; no scikit-learn needed)

#: Most RBF features :class:`RBFRidgeRegressor` accepts: its normal matrix is dense N x N
#: (20,000 features: 3.0 GiB). Raise it here if the machine has the memory.
RIDGE_MAX_FEATURES = 20_000


class IQRScaledSVR(RegressorMixin, BaseEstimator):
    """Single-output SVR with Matlab ``fitrsvm``'s target-derived defaults.

    At fit time ``C = IQR(y) / 1.349`` and ``epsilon = IQR(y) / 13.49`` (C = 1, epsilon = 0.1 when
    the IQR is zero); the values used are kept in ``C_`` and ``epsilon_``.

    Parameters
    ----------
    kernel : {"rbf", "linear"}
    gamma : float
        Gaussian kernel exp(-gamma ||x - x'||^2); Matlab's KernelScale 1 is gamma = 1.
    max_iter : int
        Solver iteration cap (-1: none).
    cache_size : float
        Kernel cache of libsvm, in MB.

    Attributes
    ----------
    C_, epsilon_ : float
    svr_ : sklearn.svm.SVR
    n_iter_ : int
        Solver iterations of the fit.
    """

    def __init__(self, kernel="rbf", gamma=1.0, max_iter=-1, cache_size=500):
        self.kernel = kernel
        self.gamma = gamma
        self.max_iter = max_iter
        self.cache_size = cache_size

    def __sklearn_tags__(self):
        return set_regressor_tags(super().__sklearn_tags__(), multi_output=False)

    def fit(self, X, y):
        X, y = validate_data(self, X, y, y_numeric=True, dtype=np.float64)
        q75, q25 = np.percentile(y, [75, 25])
        iqr = q75 - q25
        self.C_ = iqr / 1.349 if iqr > 0 else 1.0
        self.epsilon_ = iqr / 13.49 if iqr > 0 else 0.1
        self.svr_ = SVR(kernel=self.kernel, gamma=self.gamma, C=self.C_, epsilon=self.epsilon_,
                        max_iter=self.max_iter, cache_size=self.cache_size).fit(X, y)
        self.n_iter_ = int(np.max(self.svr_.n_iter_))
        return self

    def predict(self, X):
        check_is_fitted(self, "svr_")
        return self.svr_.predict(validate_data(self, X, reset=False, dtype=np.float64))


class SubsampledRegressor(RegressorMixin, BaseEstimator):
    """Fit ``estimator`` on at most ``max_samples`` rows drawn without replacement (seeded).

    Parameters
    ----------
    estimator : regressor
        Cloned and fitted on the subset.
    max_samples : int or None
        Largest number of rows used (None: all).
    random_state : int, numpy Generator or None
        Seed of the subset (``numpy.random.default_rng(random_state)``); an int gives the same
        subset on every fit.
    """

    def __init__(self, estimator=None, max_samples=2000, random_state=0):
        self.estimator = estimator
        self.max_samples = max_samples
        self.random_state = random_state

    def __sklearn_tags__(self):
        return set_regressor_tags(super().__sklearn_tags__(), multi_output=True)

    def fit(self, X, y):
        if self.estimator is None:
            raise ValueError("SubsampledRegressor needs an estimator, got estimator=None")
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        if self.max_samples is not None and X.shape[0] > self.max_samples:
            rows = np.sort(np.random.default_rng(self.random_state).choice(
                X.shape[0], int(self.max_samples), replace=False))
            X, y = X[rows], y[rows]
        self.estimator_ = clone(self.estimator).fit(X, y)
        return self

    def predict(self, X):
        check_is_fitted(self, "estimator_")
        return self.estimator_.predict(validate_data(self, X, reset=False, dtype=np.float64))


class RBFRidgeRegressor(RegressorMixin, BaseEstimator):
    """Ridge regression on the lattice RBF features: min ||S W - y||^2 + ridge ||W||^2.

    Solved through the normal equations (S^T S + ridge I) W = S^T y (sparse S, dense Cholesky
    of the N x N matrix: ~1 s for N = 4913); nodes no sample
    excites get W = 0. Inputs are normalised like DL's (fitted min/max to the lattice box) unless
    ``normalize=False``.

    Parameters
    ----------
    ridge : float
        Regularisation weight (> 0).
    lattice_low, lattice_high, lattice_spacing, width, cutoff
        The RBF lattice and its sparse evaluation radius (:class:`~learning.rbf.RBFLattice`).
    normalize : bool
        Normalise X to the lattice box with the training data's min/max.

    Raises
    ------
    LatticeSizeError
        In fit, when the lattice has more than :data:`RIDGE_MAX_FEATURES` nodes (the dense
        normal matrix would not fit in memory).

    Notes
    -----
    Passes scikit-learn's ``check_estimator`` with no skipped check; its tags declare
    ``multi_output`` and ``poor_score`` (a lattice coarse enough for the checks' 10 generic
    inputs cannot reach their R^2 > 0.5; see ``tests/learning/test_sklearn_conventions.py``).
    """

    def __init__(self, ridge=1e-3, lattice_low=-1.2, lattice_high=1.2, lattice_spacing=0.15,
                 width=None, cutoff=4.0, normalize=True):
        self.ridge = ridge
        self.lattice_low = lattice_low
        self.lattice_high = lattice_high
        self.lattice_spacing = lattice_spacing
        self.width = width
        self.cutoff = cutoff
        self.normalize = normalize

    def _features(self, X):
        Zn = X if self.normalizer_ is None else self.normalizer_.transform(X)
        indptr, indices, values = self.lattice_.sparse_csr(Zn, self.cutoff)
        return sp.csr_matrix((values, indices, indptr), shape=(X.shape[0], self.lattice_.n_nodes))

    def __sklearn_tags__(self):
        return set_regressor_tags(super().__sklearn_tags__(), multi_output=True, poor_score=True)

    def _more_tags(self):  # scikit-learn < 1.6
        return {"multioutput": True, "poor_score": True}

    def fit(self, X, y):
        if not self.ridge > 0:
            raise ValueError(f"ridge must be positive, got {self.ridge}")
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        self._y_1d = y.ndim == 1
        Y = y.reshape(len(y), -1)
        self.lattice_ = RBFLattice(self.lattice_low, self.lattice_high, self.lattice_spacing,
                                   self.width, dim=X.shape[1])
        N = self.lattice_.n_nodes
        if N > RIDGE_MAX_FEATURES:
            raise LatticeSizeError(
                f"ridge on {N:,} RBF features needs a dense {N:,} x {N:,} normal matrix "
                f"({_bytes(8.0 * N * N)}), above the limit of {RIDGE_MAX_FEATURES:,} features "
                f"({_bytes(8.0 * RIDGE_MAX_FEATURES ** 2)}); use a coarser lattice or fewer inputs, "
                "or raise learning.baselines.RIDGE_MAX_FEATURES")
        rng = (float(np.min(self.lattice_.low)), float(np.max(self.lattice_.high)))
        self.normalizer_ = Normalizer(rng).fit(X) if self.normalize else None
        S = self._features(X)
        A = (S.T @ S).toarray()
        A[np.diag_indices_from(A)] += self.ridge
        # dense Cholesky: the 3-D lattice's normal matrix fills in badly under sparse LU
        self.weights_ = sla.cho_solve(sla.cho_factor(A, check_finite=False), np.asarray(S.T @ Y),
                                      check_finite=False)
        return self

    def predict(self, X):
        check_is_fitted(self, "weights_")
        out = self._features(validate_data(self, X, reset=False, dtype=np.float64)) @ self.weights_
        return out[:, 0] if self._y_1d else out


def make_baselines(random_state: int = 0) -> dict:
    """Fresh, unfitted baseline estimators keyed by :data:`BASELINE_NAMES`.

    Each multi-output model is one single-output model per state (``MultiOutputRegressor``),
    except ``ridge_rbf``, whose per-state problems share one factorisation (identical result).
    """
    gpr_kernel = ConstantKernel(1.0, (1e-3, 1e5)) * RBF(1.0, (1e-2, 1e2)) + WhiteKernel(1e-2, (1e-8, 1e1))
    gpr = GaussianProcessRegressor(kernel=gpr_kernel, normalize_y=True, random_state=random_state)
    return {
        "tree": MultiOutputRegressor(DecisionTreeRegressor(min_samples_split=10,
                                                           random_state=random_state)),
        "tree_ensemble": MultiOutputRegressor(GradientBoostingRegressor(
            n_estimators=100, learning_rate=1.0, max_leaf_nodes=11, min_samples_leaf=5,
            random_state=random_state)),
        "gpr": MultiOutputRegressor(SubsampledRegressor(gpr, max_samples=2000,
                                                        random_state=random_state)),
        "svr_rbf": MultiOutputRegressor(IQRScaledSVR(kernel="rbf", gamma=1.0)),
        "svr_linear": MultiOutputRegressor(IQRScaledSVR(kernel="linear")),
        "ridge_rbf": RBFRidgeRegressor(),
    }
