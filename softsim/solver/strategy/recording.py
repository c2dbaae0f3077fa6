"""A step strategy that remembers the factorisation of the last Newton iteration.

:class:`KeepsLastFactorization` wraps any :class:`~.base.StepStrategy` and changes nothing about
the step: it hands Newton what the wrapped strategy hands it and keeps the last factorisation
(with the pattern it was made for and the positions it was made at). An equilibrium's
sensitivity (:mod:`softsim.sensitivity`) solves with the Hessian at the converged point; the
factorisation of the last iteration is that of a point one (quadratically small) Newton step
away, so it serves as the preconditioner of a few refinement sweeps instead of a fresh
factorisation.

A factorisation object may share its solver's storage with later ones of the same pattern
(PARDISO keeps one handle per pattern): it is valid until the next factorisation with the same
linear solver, which is what :attr:`KeepsLastFactorization.last` is used for.
"""
import numpy as np

from .base import StrategyBase


class LastFactorization:
    """What :class:`KeepsLastFactorization` remembers.

    Attributes
    ----------
    factorization : Factorization
        The factorisation Newton's last KKT step solved with (``solve(b)``).
    pattern_id : object
        The reduced pattern's id it was made for (``problem.pattern.id``).
    positions : (n, 3) ndarray
        The positions of that iteration, m.
    reused : bool
        Whether it was itself a stored (stale) factorisation.
    """

    __slots__ = ("factorization", "pattern_id", "positions", "reused")

    def __init__(self, factorization, pattern_id, positions, reused):
        self.factorization, self.pattern_id = factorization, pattern_id
        self.positions, self.reused = positions, bool(reused)


class KeepsLastFactorization(StrategyBase):
    """Any step strategy, remembering its last factorisation (see the module docstring).

    Parameters
    ----------
    inner : StepStrategy
        The strategy that makes the steps.
    """

    def __init__(self, inner):
        if isinstance(inner, KeepsLastFactorization):
            inner = inner.inner
        self.inner = inner
        self.last = None

    @property
    def name(self):
        return self.inner.name

    @property
    def linear(self):
        return self.inner.linear

    def begin_solve(self, problem):
        # ``last`` outlives a solve that factorised nothing (one started at its equilibrium): it
        # is then the factorisation of an earlier solve, which a user checks (refinement does)
        self.inner.begin_solve(problem)

    def _keep(self, context, x, fact, reused):
        self.last = LastFactorization(fact, context.problem.pattern.id, np.array(x, copy=True), reused)
        return fact

    def factorization(self, context, x, T, active, iteration):
        fact, reused = self.inner.factorization(context, x, T, active, iteration)
        return self._keep(context, x, fact, reused), reused

    def recover(self, context, x, T, active, iteration, error, reused):
        fact = self.inner.recover(context, x, T, active, iteration, error, reused)
        return self._keep(context, x, fact, False)

    def accepted(self, step_norm, previous_step_norm, converged, reused):
        self.inner.accepted(step_norm, previous_step_norm, converged, reused)

    def invalidate(self, reason="requested"):
        invalidate = getattr(self.inner, "invalidate", None)
        if invalidate is not None:
            invalidate(reason)

    def memory(self):
        return self.inner.memory()

    def set_memory(self, memory):
        self.inner.set_memory(memory)
