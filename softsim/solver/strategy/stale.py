"""The stale-Hessian strategy: a *modified Newton* method that reuses the factorisation of an
earlier iteration or time step while its iterations contract.

Each iteration asks the :class:`~.rule.ReuseRule` whether the stored factorisation may serve;
when it may, the KKT step is taken with it (an inexact Newton step; the convergence test of the
solve, its tolerance, decides how many such iterations are taken), and the step's contraction
‖dx_k‖/‖dx_(k−1)‖ is reported back to the rule (:meth:`StaleNewton.accepted`). Otherwise K is
assembled and factorised afresh (regularised as the solve says) and stored. A stale step whose
line search fails is redone at once with a fresh matrix. Terms with a dynamic pattern (contact)
always get a fresh matrix.

With ``warp`` the stored factorisation is turned by the node rotations since it was made
(:mod:`.preconditioner`): those at the start of the solve (a time step), taken once per solve,
since within one step they change by its small increment. On the 19k-tet beam of
``bench_dynamics.py`` it needs fewer refactorisations at the same tolerance.
"""
import scipy.sparse as sp

from ..linear.base import Factorization
from .base import StrategyBase
from .preconditioner import StoredFactorization, StoresFactorization, node_rotations
from .rule import ReuseRule


class StaleNewton(StoresFactorization, StrategyBase):
    """A stale-Hessian (modified) Newton strategy (see the module docstring); also a linear
    solver (``factorize`` is the base solver's, exact, and stores the factorisation).

    Parameters
    ----------
    base : linear solver or None
        The direct solver that factorises (default None: PARDISO where MKL loads, else SuperLU;
        SuperLU cannot tell an indefinite matrix, so reuse then relies on the contraction and
        line-search rules alone).
    max_contraction, max_age
        See :class:`~.rule.ReuseRule`.
    warp : bool
        Turn the stored factorisation by the node rotations since it was made.
    name : str
        The registry name (``"stale"``, ``"stale_warp"`` with ``warp``).
    """

    @staticmethod
    def is_available() -> bool:
        return True

    def __init__(self, base=None, max_contraction=0.25, max_age=None, warp=False, name=None):
        self.stored = StoredFactorization(base, ReuseRule(max_contraction, max_age), warp)
        self.name = name or ("stale_warp" if warp else "stale")
        self._solve_rotations = None   # node rotations of this solve's stale steps (warp)

    # ------------------------------------------------------------------ linear solver
    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None, indefinite=False) -> Factorization:
        """Factorise K exactly with the base solver and keep the factorisation for reuse."""
        fact = self.base.factorize(K_upper, pattern_id, indefinite=indefinite)
        self.rule.store(pattern_id, None if indefinite else fact)
        return fact

    def record_rotations(self, rotations):
        """The node rotations (n, 3, 3) of the configuration just factorised."""
        self.stored.record(rotations, copy=True)

    def stale(self, pattern_id, rotations=None, free=None):
        """The stored factorisation of ``pattern_id`` if the rule allows its reuse (turned by
        ``rotations``, the node rotations now, where it warps; ``free``: the pattern's free dofs),
        else None."""
        entry = self.rule.reusable(pattern_id)
        if entry is None:
            return None
        return self.stored.turned(entry[0], rotations, free)

    def invalidate(self, reason="requested"):
        """See :meth:`ReuseRule.invalidate <.rule.ReuseRule.invalidate>`."""
        self.rule.invalidate(reason)

    def observe(self, step_norm, previous_step_norm=None, converged=False):
        """See :meth:`ReuseRule.observe <.rule.ReuseRule.observe>`."""
        self.rule.observe(step_norm, previous_step_norm, converged)

    # ------------------------------------------------------------------ step strategy
    def begin_solve(self, problem):
        self._solve_rotations = None

    def factorization(self, context, x, T, active, iteration):
        p = context.problem
        if any(t.dynamic for t in p.terms):
            self.rule.invalidate("pattern")
        else:
            if not self.warp:
                fact = self.stale(p.pattern.id)
            else:
                if self._solve_rotations is None:
                    self._solve_rotations = node_rotations(p)
                fact = self.stale(p.pattern.id, rotations=self._solve_rotations, free=p.pattern.free)
            if fact is not None:
                return fact, True
        return self.factorize_step(context, x, T, active, iteration), False

    def factorize_step(self, context, x, T, active, iteration, regularize=False):
        fact = context.fresh(self, x, T, active, iteration, regularize)
        if self.warp:   # this solve's later stale steps turn by nothing
            self._solve_rotations = node_rotations(context.problem)
            self.record_rotations(self._solve_rotations)
        return fact

    def accepted(self, step_norm, previous_step_norm, converged, reused):
        if reused:   # the contraction ‖dx_k‖/‖dx_(k-1)‖ of a stale iteration
            self.rule.observe(step_norm, previous_step_norm, converged)
