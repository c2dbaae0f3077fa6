"""Hessian regularisation strategies of Newton's method: how the KKT matrix is made factorisable.

- ``auto``: the exact Hessian; only when its Cholesky factorisation fails (K indefinite) are the
  blocks of the terms that ask for it (``needs_projection``: elasticity) projected to SPD for that
  iteration;
- ``exact``: never regularise (Bunch–Kaufman solve of an indefinite system);
- ``projected``: always project;
- ``shift``: Levenberg–Marquardt, K + τ diag(K) with τ = 1e-3, ×10 until the Cholesky
  factorisation succeeds.

``regularize_first_iteration`` skips the exact attempt in the first iteration of a solve and
regularises at once: for warm starts known to be off equilibrium, whose Hessian is indefinite,
it saves a failed factorisation and a symbolic re-analysis.
"""
from contextlib import contextmanager

import numpy as np

from ..errors import SolverDivergedError

MODES = ("auto", "exact", "projected", "shift")


class Regularization:
    """A Hessian regularisation strategy (see the module docstring).

    Parameters
    ----------
    mode : {"auto", "exact", "projected", "shift"}
    regularize_first_iteration : bool
    """

    def __init__(self, mode="auto", regularize_first_iteration=False):
        if mode not in MODES:
            raise ValueError(f"hessian must be 'auto', 'exact', 'projected' or 'shift', got {mode!r}")
        self.mode = mode
        self.regularize_first_iteration = bool(regularize_first_iteration)

    @contextmanager
    def using(self, regularize_first_iteration: bool):
        """Within the ``with`` block, the first iteration of every solve regularises at once (or
        not); the previous setting comes back afterwards, also on an error."""
        previous = self.regularize_first_iteration
        self.regularize_first_iteration = bool(regularize_first_iteration)
        try:
            yield self
        finally:
            self.regularize_first_iteration = previous

    def with_options(self, mode=None, regularize_first_iteration=None) -> "Regularization":
        """This regularisation with ``mode`` and ``regularize_first_iteration`` changed where given
        (itself when nothing changes): the regularisation of one solve's options."""
        mode = self.mode if mode is None else mode
        first = self.regularize_first_iteration if regularize_first_iteration is None else \
            bool(regularize_first_iteration)
        if mode == self.mode and first == self.regularize_first_iteration:
            return self
        return Regularization(mode, first)

    def factorize(self, problem, linear, x, T, active, iteration, result, where="", regularize=False, attempt=None):
        """Assemble K of ``problem`` at x and factorise it with ``linear`` (regularised as needed,
        or at once with ``regularize``: the exact matrix was found indefinite already); counts
        regularised iterations in ``result.projected_iterations``. ``attempt()``, where given, is
        the exact attempt in the ``auto`` mode instead of assembling K (a Krylov strategy's
        matrix-free K: None when it has none to offer); an indefinite one goes on to the
        projection. Returns the factorisation."""
        mode = self.mode
        exact_ok = mode != "projected" and not regularize and \
            not (iteration == 0 and self.regularize_first_iteration)
        fact = data = K = None
        if exact_ok and mode == "auto" and attempt is not None:
            fact = attempt()
            if fact is not None:
                if _usable(fact):
                    return fact
                exact_ok = False   # that was the exact attempt
        if exact_ok or mode in ("exact", "shift"):
            data = problem.assemble(x, T, active)
            K = problem.matrix(data)
        if exact_ok:
            fact = linear.factorize(K, problem.pattern.id)
        if not _usable(fact):
            if mode == "exact":
                fact = linear.factorize(K, problem.pattern.id, indefinite=True)
            elif mode == "shift":
                slots = problem.assembler.diagonal_slots
                diag = data[slots]
                tau = 1e-3
                while not _usable(fact):
                    shifted = data.copy()
                    shifted[slots] += tau * np.abs(diag)
                    fact = linear.factorize(problem.matrix(shifted), problem.pattern.id)
                    tau *= 10.0
                    if tau > 1e6:
                        raise SolverDivergedError(f"{where}no SPD shift of the Hessian found", result.residual_history)
                result.projected_iterations += 1
            else:  # project the blocks that need it to SPD for this iteration
                K = problem.matrix(problem.assemble(x, T, active, project=True))
                fact = linear.factorize(K, problem.pattern.id)
                if fact.solve is None:  # semi-definite after projection: pivot instead
                    fact = linear.factorize(K, problem.pattern.id, indefinite=True)
                result.projected_iterations += 1
        return fact


def _usable(fact) -> bool:
    return fact is not None and fact.solve is not None and not (fact.negative_eigenvalues or 0) > 0
