"""Names of the learning package's registries, importable without scikit-learn.

:data:`BASELINE_NAMES` keys :func:`learning.baselines.make_baselines` (which needs scikit-learn);
the experiment's configuration validates ``[evaluation] baselines`` against it without importing
the estimators.
"""

#: The baseline regressors of the paper's Table I, in its column order.
BASELINE_NAMES = ("tree", "tree_ensemble", "gpr", "svr_rbf", "svr_linear", "ridge_rbf")
