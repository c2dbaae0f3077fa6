"""When a stored factorisation may still be used: the refactorisation rule of the reuse strategies.

A factorisation of K(x_k) is reused as long as

1. the free-dof sparsity pattern is the same (``pattern_id``; a fixed-set switch or a new
   assembler refactorises) and no term of the problem has a *dynamic* pattern (contact: the
   stale-Hessian strategy does not ask for a stored factorisation then);
2. it is positive definite (a Bunch-Kaufman factorisation of an indefinite matrix is never
   reused; a projected or shifted one is: it is SPD);
3. the last iteration taken with it contracted: θ = ‖dx_k‖/‖dx_(k−1)‖ ≤ ρ_max, the ratio of
   the Newton increments of consecutive iterations of one solve (the test of implicit
   Runge-Kutta codes for recomputing their Jacobian; the residual itself is no measure here:
   the first iteration of a time step may raise the relative residual even with the exact
   matrix), with ``max_contraction`` ρ_max (default 0.25: each stale iteration gains at least
   a factor 4). The first iteration of a solve and an iteration that met the solve's
   tolerance are not judged;
4. its line search succeeded (a failed stale step is redone at once with a fresh matrix: a
   stale matrix is never the reason a solve fails);
5. it has been used for at most ``max_age`` iterations (default: no limit);
6. for a Krylov strategy: the last CG solve converged within ``max_cg_iterations``.

:attr:`ReuseRule.reasons` counts which rule triggered each refactorisation (``"first"``,
``"pattern"``, ``"contraction"``, ``"line search"``, ``"age"``, ``"cg iterations"``,
``"indefinite"``, ``"requested"``).
"""
from collections import Counter


class ReuseRule:
    """When a stored factorisation may be reused (see the module docstring).

    Parameters
    ----------
    max_contraction : float
        ρ_max in (0, 1): the largest residual ratio r_(k+1)/r_k of an iteration taken with a
        stale factorisation before the next iteration refactorises.
    max_age : int or None
        Most iterations one factorisation serves (None: no limit).

    Attributes
    ----------
    factorizations : int
        Fresh factorisations recorded.
    reuses : int
        Iterations served by a stored factorisation.
    reasons : collections.Counter
        Why each fresh factorisation was made (the rule that triggered it).
    """

    def __init__(self, max_contraction=0.25, max_age=None):
        if not 0.0 < float(max_contraction) < 1.0:
            raise ValueError(f"max_contraction must lie in (0, 1), got {max_contraction}")
        if max_age is not None and int(max_age) < 1:
            raise ValueError(f"max_age must be >= 1 iterations or None, got {max_age}")
        self.max_contraction = float(max_contraction)
        self.max_age = None if max_age is None else int(max_age)
        self.factorizations = 0
        self.reuses = 0
        self.reasons = Counter()
        self._stored = {}          # pattern id -> (factorisation, matrix it factorises)
        self._age = 0
        self._pending = "first"    # why the next request must refactorise (None: it may reuse)

    def store(self, pattern_id, fact, K_upper=None):
        """Record a fresh factorisation of ``K_upper`` for ``pattern_id`` (only a positive-definite
        one is kept for reuse)."""
        self.factorizations += 1
        self.reasons[self._pending or "requested"] += 1
        self._pending = None
        self._age = 0
        if fact is None or fact.indefinite:
            self._stored.pop(pattern_id, None)
            self._pending = "indefinite"
            return
        self._stored = {pattern_id: (fact, K_upper)}   # one pattern at a time: memory stays bounded

    def reusable(self, pattern_id):
        """The stored (factorisation, matrix) for ``pattern_id`` if the rule allows its reuse,
        else None (and the next :meth:`store` records why)."""
        if self._pending is not None:
            return None
        entry = self._stored.get(pattern_id)
        if entry is None:
            self._pending = "pattern"
            return None
        if self.max_age is not None and self._age >= self.max_age:
            self._pending = "age"
            return None
        self._age += 1
        self.reuses += 1
        return entry

    def observe(self, step_norm, previous_step_norm=None, converged=False):
        """Judge an iteration taken with a stale factorisation by its contraction
        θ = ‖dx_k‖/‖dx_(k−1)‖ (the Newton increments of consecutive iterations of one solve):
        refactorise next time if θ > ``max_contraction``, unless the iteration converged or was
        the first of its solve (``previous_step_norm`` None: nothing to compare with)."""
        if converged or previous_step_norm is None:
            return
        if not step_norm <= self.max_contraction * previous_step_norm:
            self._pending = "contraction"

    def invalidate(self, reason="requested"):
        """Refactorise at the next request (``reason`` is counted in :attr:`reasons`)."""
        self._pending = reason

    def summary(self) -> dict:
        return {"factorizations": self.factorizations, "reuses": self.reuses, "reasons": dict(self.reasons)}
