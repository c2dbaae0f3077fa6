"""The step-strategy protocol: how Newton's KKT step gets its matrix, and what a strategy does
after a step (polysolve's ``DescentStrategy`` idea).

:class:`~softsim.solver.newton.Newton` is a loop over a :class:`~softsim.solver.problem.Problem`
and a line search that asks its strategy, once per iteration, for the factorisation the KKT step
solves with (:meth:`StepStrategy.factorization`: a fresh, regularised one, a stored one, or a
Krylov solve preconditioned by a stored one). After the step it tells the strategy how the step
went (:meth:`StepStrategy.accepted`); when the step failed (a line search that found no decrease,
an indefinite matrix a preconditioner hid) it asks for a matrix to redo it with
(:meth:`StepStrategy.recover`). A strategy may remember things between solves and time steps
(:meth:`StepStrategy.memory`, :meth:`StepStrategy.set_memory`: a time integrator keeps that in
its checkpoint, so a restored run repeats the original bit for bit). Newton calls nothing else.

Fresh factorisations go through :meth:`StepContext.fresh`: the call's
:class:`~softsim.solver.regularization.Regularization` (exact / projected / shift) on the
strategy's linear solver, counted in the solve's result.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

from ...errors import IndefiniteMatrixError


class StepContext:
    """What a strategy may use during one Newton solve.

    Attributes
    ----------
    problem : Problem
        The terms, constraints and free-dof pattern of the solve.
    regularization : Regularization
        How a fresh matrix is made factorisable in this solve.
    result : SolveResult
        The solve's counters (``factorizations``, ``projected_iterations``, ...).
    where : str
        Prefix of error messages.
    """

    __slots__ = ("problem", "regularization", "result", "where")

    def __init__(self, problem, regularization, result, where=""):
        self.problem, self.regularization, self.result, self.where = problem, regularization, result, where

    def fresh(self, linear, x, T, active, iteration, regularize=False, attempt=None):
        """Assemble K at x and factorise it with ``linear``, regularised as the regularisation
        says (at once with ``regularize``); ``attempt()``, if given, is tried first as the exact
        factorisation (None: it has nothing to offer). Counts one factorisation."""
        self.result.factorizations += 1
        return self.regularization.factorize(self.problem, linear, x, T, active, iteration, self.result,
                                             self.where, regularize, attempt)


@runtime_checkable
class StepStrategy(Protocol):
    """How Newton's KKT step is solved (see the module docstring).

    Attributes
    ----------
    name : str
        The registry name (:func:`~softsim.solver.linear.make_linear_solver`).
    linear : LinearSolver
        The linear solver it factorises with (itself for the reuse strategies).
    """

    name: str

    @property
    def linear(self): ...

    def begin_solve(self, problem) -> None:
        """Called once at the start of every Newton solve."""

    def factorization(self, context: StepContext, x, T, active, iteration: int):
        """(factorisation, reused): what the KKT step at positions x (multipliers T, active set)
        solves with; ``reused`` says whether it is a stored one (not assembled for this step)."""

    def recover(self, context: StepContext, x, T, active, iteration: int, error, reused: bool):
        """A factorisation to redo the iteration with after the step failed with ``error``
        (:class:`~softsim.errors.SolverDivergedError` from the line search,
        :class:`~softsim.errors.IndefiniteMatrixError` from a Krylov solve), or raise ``error``."""

    def accepted(self, step_norm: float, previous_step_norm, converged: bool, reused: bool) -> None:
        """After an accepted step of length ‖dx‖ (``previous_step_norm``: the last iteration's of
        this solve, None in its first); ``converged``: it met the solve's tolerance."""

    def memory(self) -> dict:
        """What the next solves depend on besides the problem, as read-only arrays ({}: nothing)."""

    def set_memory(self, memory) -> None:
        """Continue from a :meth:`memory` (empty or another strategy's: start afresh)."""


class StrategyBase:
    """Defaults of :class:`StepStrategy`: nothing remembered, nothing observed; a failed step is
    redone with a fresh factorisation (regularised at once when a preconditioner hid an
    indefinite matrix) where the failed one was a stored one, and raised otherwise."""

    name = "strategy"

    @property
    def linear(self):
        return self

    def begin_solve(self, problem):
        pass

    def factorize_step(self, context, x, T, active, iteration, regularize=False):
        """K at x factorised (or preconditioned) through the solve's regularisation: a fresh
        matrix for this step (subclasses add what they record with it)."""
        return context.fresh(self.linear, x, T, active, iteration, regularize)

    def recover(self, context, x, T, active, iteration, error, reused):
        if isinstance(error, IndefiniteMatrixError):
            # a Krylov solve met negative curvature that its stored preconditioner hid: the
            # iteration is redone with the regularised (projected) Hessian
            return self.factorize_step(context, x, T, active, iteration, regularize=True)
        if not reused:
            raise error
        # a stale matrix is never why a solve fails: refactorise and redo the iteration
        self.invalidate("line search")
        return self.factorize_step(context, x, T, active, iteration)

    def invalidate(self, reason="requested"):
        """Refactorise at the next request (strategies that store factorisations)."""

    def accepted(self, step_norm, previous_step_norm, converged, reused):
        pass

    def memory(self) -> dict:
        return {}

    def set_memory(self, memory):
        pass
