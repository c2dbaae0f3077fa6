"""Every scikit-learn-style estimator of ``learning`` passes scikit-learn's own estimator checks.

The instances are checked with small settings so that the whole file runs in well under a
minute: the checks fit on generic data with up to 10 inputs, and a Gaussian lattice of the
paper's 17 points per axis over 10 inputs has 2e12 nodes (refused by the size guard). A
lattice of 2 points per axis (spacing 2.4 on [-1.2, 1.2], width 1.2, cutoff 2 widths) has
2^10 = 1024 nodes over 10 inputs.

No check is skipped or expected to fail (``expected_failed_checks`` is empty). Two properties
are declared through ``__sklearn_tags__`` instead:

* ``multi_output``: DL, RBF ridge and the subsampling wrapper accept y of shape (n, p);
* ``poor_score`` for DL and RBF ridge: on the checks' generic 10-input data a 2-point-per-axis
  lattice cannot reach the R^2 > 0.5 that ``check_regressors_train`` asks for (measured: both
  fail it without the tag), which says nothing about the paper's 3-input problem.

The composed baselines of :func:`learning.baselines.make_baselines` are scikit-learn's own
estimators (``MultiOutputRegressor`` of trees, boosting, GPR, SVR) around the ones checked here.
The pandas checks run with pandas from the ``test`` extra. ``check_array_api_input`` (with
the NumPy namespace, since the estimators declare no array-API support) needs the environment
variable ``SCIPY_ARRAY_API=1``; it is set for that check alone, because SciPy reads it only at
import, so the rest of the suite keeps SciPy's default mode. No check is skipped.
"""
import pytest
from sklearn.linear_model import Ridge
from sklearn.utils.estimator_checks import parametrize_with_checks

from learning.baselines import IQRScaledSVR, RBFRidgeRegressor, SubsampledRegressor
from learning.deterministic import DeterministicLearningRegressor
from learning.recursive import RLSDeterministicRegressor, RLSDeterministicRegressorCV

SMALL_LATTICE = dict(lattice_spacing=2.4, width=1.2, cutoff=2.0)

#: The cross-validated RLS estimator refits on every held-out split inside each check (about 100 s
#: of the ~45 checks on a 2-core machine): its checks run in the slow selection only.
SLOW_ESTIMATORS = [
    RLSDeterministicRegressorCV(eta_factors=(1.0,), ridges=(1e-3, 1e-1), validation_block=2,
                                lattice_spacing=2.4, cutoff=2.0),
]

ESTIMATORS = [
    RLSDeterministicRegressor(**SMALL_LATTICE),                         # the RLS identifier (issue 14)
    DeterministicLearningRegressor(passes=2, **SMALL_LATTICE),           # the Taichi recursion
    RBFRidgeRegressor(**SMALL_LATTICE),
    IQRScaledSVR(kernel="rbf"),
    IQRScaledSVR(kernel="linear"),
    SubsampledRegressor(Ridge(), max_samples=50, random_state=3),
]


def expected_failed_checks(estimator):
    """None: every check passes (see the module docstring for the declared tags)."""
    return {}


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=expected_failed_checks)
def test_sklearn_estimator_checks(estimator, check, monkeypatch):
    if "check_array_api_input" in repr(check):
        monkeypatch.setenv("SCIPY_ARRAY_API", "1")
    check(estimator)


@pytest.mark.slow
@parametrize_with_checks(SLOW_ESTIMATORS, expected_failed_checks=expected_failed_checks)
def test_sklearn_estimator_checks_of_the_cross_validated_rls(estimator, check, monkeypatch):
    test_sklearn_estimator_checks(estimator, check, monkeypatch)
