"""scikit-learn conventions shared by the estimators of :mod:`learning`.

Input validation goes through scikit-learn's own ``validate_data`` / ``check_X_y`` (so the error
messages are the ones scikit-learn users know: NaN/inf, complex, sparse, empty, 1-D X, feature
count at predict time), and ``check_is_fitted`` raises ``NotFittedError`` before fit.
scikit-learn is imported lazily by the modules that use this one (``learning`` itself does not
need it to import).
"""
from __future__ import annotations

from sklearn.utils.validation import check_is_fitted, check_X_y  # noqa: F401

try:  # scikit-learn >= 1.6
    from sklearn.utils.validation import validate_data
except ImportError:  # pragma: no cover - older scikit-learn
    def validate_data(estimator, X="no_validation", y="no_validation", reset=True, **kwargs):
        """``estimator._validate_data`` of scikit-learn < 1.6 under the >= 1.6 name."""
        return estimator._validate_data(X, y, reset=reset, **kwargs)


def set_regressor_tags(tags, multi_output: bool = True, poor_score: bool = False):
    """Adjust the tags of ``super().__sklearn_tags__()`` in place and return them."""
    tags.target_tags.multi_output = multi_output
    tags.regressor_tags.poor_score = poor_score
    return tags
