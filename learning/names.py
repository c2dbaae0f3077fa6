"""Names of the learning package's registries, importable without scikit-learn.

:data:`DL_MODELS` names the deterministic-learning models of the experiment's tables;
:data:`BASELINE_NAMES` keys :func:`learning.baselines.make_baselines` (which needs scikit-learn);
the experiment's configuration validates ``[evaluation] baselines`` against it without importing
the estimators.
"""

#: The baseline regressors of the paper's Table I, in its column order.
BASELINE_NAMES = ("tree", "tree_ensemble", "gpr", "svr_rbf", "svr_linear", "ridge_rbf")

#: The deterministic-learning models of the experiment's tables: the paper's eqs 3/4/9/11 (the
#: faithful mode, NLMS law and eq 11 combination) and the improved one of :mod:`learning.recursive`
#: (RLS law, information-weighted combination, eta and ridge chosen on held-out steps).
DL_MODELS = ("DL", "DL_rls")
