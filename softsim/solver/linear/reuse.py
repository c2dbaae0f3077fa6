"""Reusing a factorisation across Newton iterations and time steps (a stale-Hessian Newton).

Two solvers share one rule for when a stored factorisation may still be used:

- :class:`StaleFactorSolver` (registry name ``"stale"``): a *modified Newton* method. Newton
  (:class:`~softsim.solver.newton.Newton`) asks it for the stored factorisation of an earlier
  iteration or time step (:meth:`StaleFactorSolver.stale`) and, when the rule allows, takes its
  step with that matrix instead of assembling and factorising a new one: the step is then an
  inexact Newton step, and the convergence test of the solve (its tolerance) decides how many
  such iterations are taken. Only a fresh factorisation is assembled when the rule says so.
- :class:`StalePreconditionedCG` (registry name ``"pardiso_pcg"``): the matrix is assembled at
  every iteration, and K dx = b is solved to a relative residual ``tolerance`` by conjugate
  gradients preconditioned with the stored factorisation (one triangular solve per CG
  iteration); it refactorises when CG needs more than ``max_cg_iterations``. The solution is
  the exact-Newton step to that tolerance.

The refactorisation rule (:class:`ReuseRule`). A factorisation of K(x_k) is reused as long as

1. the free-dof sparsity pattern is the same (``pattern_id``; a fixed-set switch or a new
   assembler refactorises) and no term of the problem has a *dynamic* pattern (contact: Newton
   does not ask for a stale factorisation then);
2. it is positive definite (a Bunch-Kaufman factorisation of an indefinite matrix is never
   reused; a projected or shifted one is: it is SPD);
3. the last iteration taken with it contracted: θ = ‖dx_k‖/‖dx_(k−1)‖ ≤ ρ_max, the ratio of
   the Newton increments of consecutive iterations of one solve (the test of implicit
   Runge-Kutta codes for recomputing their Jacobian; the residual itself is no measure here:
   the first iteration of a time step may raise the relative residual even with the exact
   matrix), with ``max_contraction`` ρ_max (default 0.25: each stale iteration gains at least
   a factor 4). The first iteration of a solve and an iteration that met the solve's
   tolerance are not judged;
4. its line search succeeded (Newton refactorises at once and redoes the iteration with the
   exact matrix when a stale step fails: a stale matrix is never the reason a solve fails);
5. it has been used for at most ``max_age`` iterations (default: no limit);
6. for :class:`StalePreconditionedCG`: the last CG solve converged within
   ``max_cg_iterations``.

:attr:`ReuseRule.reasons` counts which rule triggered each refactorisation (``"first"``,
``"pattern"``, ``"contraction"``, ``"line search"``, ``"age"``, ``"cg iterations"``,
``"indefinite"``, ``"requested"``).

Warping (:class:`WarpedStaleFactorSolver`, registry name ``"stale_warp"``). On a slender body
in motion most of the change of K between steps is rotation: an element turned by R has the
stiffness Q K Qᵀ (Q = diag(R, ...)), and a turn of a few milliradians mixes the axial stiffness
into the soft bending directions, so an unrotated stale matrix soon contracts poorly. The
warped solver keeps the node rotations R⁰_v (:meth:`SoftBody.nodal_rotations
<softsim.body.SoftBody.nodal_rotations>`) of the configuration it factorised and solves a
stale step with W K⁰⁻¹ Wᵀ, W = diag(R_v R⁰_vᵀ) over the free nodes — the stored factor turned
by the rotation since (SOFA's ``WarpPreconditioner`` idea, here as the matrix of a modified
Newton step). The solve is still an inexact Newton step, judged by the same rule; on the
19k-tet beam of ``bench_dynamics.py`` it needs fewer refactorisations at the same tolerance.
"""
from collections import Counter

from math import comb

import numpy as np
import scipy.sparse as sp

from ...errors import IndefiniteMatrixError
from .base import Factorization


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


def _direct(base, precision="double"):
    """The direct solver that factorises: ``base`` itself, or (None) PARDISO where MKL loads (in
    ``precision``), else SuperLU (the preference of ``"auto"``; always double precision)."""
    if base is not None:
        if not callable(getattr(base, "factorize", None)):
            raise TypeError(f"base must be a linear solver with factorize(), got {type(base).__name__}")
        return base
    from .pardiso import PardisoSolver
    from .splu import ScipySolver
    try:
        return PardisoSolver(precision=precision)
    except (ImportError, OSError):
        return ScipySolver()


class StaleFactorSolver:
    """A direct solver whose factorisations Newton may reuse across iterations and time steps
    (a stale-Hessian, modified Newton method; see the module docstring for the rule).

    ``factorize`` is the base solver's (exact); Newton calls :meth:`stale` first and uses the
    stored factorisation when the rule allows, then reports the iteration's contraction with
    :meth:`observe` (and a failed line search with :meth:`invalidate`).

    Parameters
    ----------
    base : linear solver or None
        The direct solver that factorises (default None: PARDISO where MKL loads, else SuperLU;
        SuperLU cannot tell an indefinite matrix, so reuse then relies on the contraction and
        line-search rules alone).
    max_contraction, max_age
        See :class:`ReuseRule`.
    """

    name = "stale"
    reuses_factorizations = True   #: Newton asks :meth:`stale` before it assembles a matrix

    @staticmethod
    def is_available() -> bool:
        return True

    def __init__(self, base=None, max_contraction=0.25, max_age=None):
        self.base = _direct(base)
        self.rule = ReuseRule(max_contraction, max_age)

    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None, indefinite=False) -> Factorization:
        """Factorise K exactly with the base solver and keep the factorisation for reuse."""
        fact = self.base.factorize(K_upper, pattern_id, indefinite=indefinite)
        self.rule.store(pattern_id, None if indefinite else fact)
        return fact

    def stale(self, pattern_id):
        """The stored factorisation of ``pattern_id`` if the rule allows its reuse, else None."""
        entry = self.rule.reusable(pattern_id)
        return None if entry is None else entry[0]

    def observe(self, step_norm, previous_step_norm=None, converged=False):
        """See :meth:`ReuseRule.observe`."""
        self.rule.observe(step_norm, previous_step_norm, converged)

    def invalidate(self, reason="requested"):
        """See :meth:`ReuseRule.invalidate`."""
        self.rule.invalidate(reason)


class _SymmetricOperator:
    """y = K x from the upper triangle U of K: U x + Uᵀ x − diag(U) x (no full matrix built)."""

    def __init__(self, K_upper):
        self.U = K_upper
        self.Ut = K_upper.T.tocsr()
        self.diag = K_upper.diagonal()

    def __matmul__(self, x):
        return self.U @ x + self.Ut @ x - self.diag * x


class _SymmetricPattern:
    """The full symmetric CSR pattern of an upper-triangle pattern, built once per pattern: the
    full matrix of new upper values is then one gather (``operator``), and y = K x one CSR
    product instead of a transpose per call."""

    def __init__(self, K_upper):
        U = K_upper.tocsr()
        n = U.shape[0]
        rows = np.repeat(np.arange(n), np.diff(U.indptr))
        cols = U.indices
        off = rows != cols
        slot = np.arange(U.nnz)
        r = np.concatenate([rows, cols[off]])
        c = np.concatenate([cols, rows[off]])
        order = np.lexsort((c, r))
        self.gather = np.concatenate([slot, slot[off]])[order]
        self.indices = c[order].astype(U.indices.dtype)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=n))]).astype(U.indptr.dtype)
        self.shape, self.nnz = U.shape, U.nnz
        self._upper_indices = U.indices.copy()

    def matches(self, K_upper) -> bool:
        return K_upper.shape == self.shape and K_upper.nnz == self.nnz and \
            np.array_equal(K_upper.indices, self._upper_indices)

    def operator(self, K_upper) -> sp.csr_matrix:
        """The full symmetric matrix whose upper triangle is ``K_upper`` (same pattern)."""
        return sp.csr_matrix((K_upper.data[self.gather], self.indices, self.indptr), shape=self.shape)


class _PCGFactorization(Factorization):
    """CG on K, preconditioned by a stored factorisation; an exact factorisation of K when CG
    does not converge within the solver's ``max_cg_iterations``."""

    negative_eigenvalues = 0

    def __init__(self, solver, K_upper, preconditioner, pattern_id, operator=None, assemble=None, fresh=False):
        self._solver, self._K, self._M, self._pattern_id = solver, K_upper, preconditioner, pattern_id
        self._fresh = fresh         # the preconditioner is K's own (single-precision) factorisation
        self._assemble = assemble   # makes K_upper when a matrix-free solve must refactorise
        self._A = solver._operator(K_upper, pattern_id) if operator is None else operator
        self.iterations = []

    def _matrix(self):
        if self._K is None:
            self._K = self._assemble()
        return self._K

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        if b.ndim == 2:
            return np.column_stack([self._solve(b[:, j], j) for j in range(b.shape[1])]) if b.shape[1] else \
                np.zeros((b.shape[0], 0))
        return self._solve(b, 0)

    def _solve(self, b, column):
        s = self._solver
        key = (_portable(self._pattern_id), column)
        x = _pcg(self._A, self._M.solve, b, s.tolerance, s.max_cg_iterations, s._guess(key))
        if x is None and self._fresh:   # not even K's own rounded factorisation: solve exactly
            y = s._exact_solver().factorize(self._matrix(), ("exact", self._pattern_id)).solve(b)
            self.iterations.append(-1)
            s._remember(key, y)
            return y
        if x is None:   # too slow (or a direction of non-positive curvature): refactorise now
            s.rule.invalidate("cg iterations")
            fresh = s.factorize(self._matrix(), self._pattern_id)
            if fresh.indefinite:
                raise IndefiniteMatrixError(f"{s.name}: the matrix is not positive definite (its stale "
                                            "preconditioner hid it)")
            self._M = fresh._M if isinstance(fresh, _PCGFactorization) else fresh   # the factorisation itself
            self.iterations.append(-1)
            y = fresh.solve(b)
            s._remember(key, y)
            return y
        self.iterations.append(x[1])
        s.cg_iterations += x[1]
        s._remember(key, x[0])
        return x[0]


def _pcg(A, precondition, b, tolerance, max_iterations, guess=None):
    """Preconditioned CG to ‖b − A x‖ ≤ tolerance ‖b‖: (x, iterations), or None when it needs
    more than ``max_iterations`` or meets non-positive curvature.

    From x = 0, or from the best multiple of ``guess`` (an earlier solution): x₀ = α d with
    α = dᵀb / dᵀA d, the point of the line through d closest to the solution in the energy norm
    (so the start is never worse than x = 0 in that norm; one extra product)."""
    bnorm = float(np.linalg.norm(b))
    if bnorm == 0.0:
        return np.zeros_like(b), 0
    x = np.zeros_like(b)
    r = b.copy()
    if guess is not None and guess.shape == b.shape:
        Ad = A @ guess
        dAd = float(guess @ Ad)
        if dAd > 0.0:
            alpha = float(guess @ b) / dAd
            x = alpha * guess
            r -= alpha * Ad
            if float(np.linalg.norm(r)) <= tolerance * bnorm:
                return x, 0
    z = precondition(r)
    p = z.copy()
    rz = float(r @ z)
    for it in range(1, max_iterations + 1):
        q = A @ p
        pq = float(p @ q)
        if not pq > 0.0:
            return None
        alpha = rz / pq
        x += alpha * p
        r -= alpha * q
        if float(np.linalg.norm(r)) <= tolerance * bnorm:
            return x, it
        z = precondition(r)
        rz_new = float(r @ z)
        p *= rz_new / rz
        p += z
        rz = rz_new
    return None


def _portable(pattern_id):
    """The part of a pattern id that is the same in another process (the free-dof mask bytes of
    :class:`~softsim.solver.assembly.ReducedPattern` ids), else the id itself."""
    if isinstance(pattern_id, tuple) and len(pattern_id) == 2 and isinstance(pattern_id[1], bytes):
        return pattern_id[1]
    return pattern_id


def _read_only(a) -> np.ndarray:
    """``a`` itself if it is a read-only array (shared: memories replace arrays, never write them),
    else a read-only copy."""
    if isinstance(a, np.ndarray) and not a.flags.writeable:
        return a
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


class StalePreconditionedCG:
    """CG on the current matrix, preconditioned by the factorisation of an earlier one.

    ``factorize(K)`` factorises K exactly the first time (and whenever the rule of
    :class:`ReuseRule` or a slow CG asks for it); otherwise it returns a factorisation whose
    ``solve`` runs CG on K preconditioned by the stored factorisation, to a relative residual
    ``tolerance``. Indefiniteness of K is detected by a fresh factorisation only (when CG meets
    negative curvature, or needs more than ``max_cg_iterations``).

    Parameters
    ----------
    base : linear solver or None
        The direct solver of the preconditioner (default None: PARDISO where MKL loads, else
        SuperLU).
    tolerance : float
        Relative residual ‖b − K x‖/‖b‖ of every CG solve.
    max_cg_iterations : int
        CG iterations beyond which the solve refactorises K and solves directly (the next
        ``factorize`` then reuses that factorisation).
    max_age : int or None
        See :class:`ReuseRule`.
    warm_start : bool or int
        Start CG from the best multiple of d, the polynomial extrapolation of the last solutions
        of the same pattern and right-hand side column (order p: ``True`` = 3, the cubic
        4 d₁ − 6 d₂ + 4 d₃ − d₄; 1: linear, 2 d₁ − d₂; 0: the last solution; lower orders while
        fewer solutions are known): x₀ = α d, α = dᵀb / dᵀK d, never farther from the solution
        than x = 0 in the energy norm (one extra product), not from zero. ``False``: from zero.
        Where a solution lies farther than half its norm from its extrapolation (the trajectory
        turned: a new load, a switch), the older solutions are forgotten.
        A time step's Newton step changes smoothly from step to step, so CG meets the tolerance
        in fewer iterations (CG iterations per step on the 19k-tet beam at 1e-3: 3.75 from zero,
        3.33 from the last solution, 3.07 linear, 2.6 quadratic, 2.15 cubic, 1.98 quartic). The
        stopping test is the same, so the accuracy of every solve is.
    matrix_free : bool
        Let Newton give K as the terms' Hessian-vector products
        (:meth:`factorize_operator`, where every term of the problem has them: linear tets,
        inertia, Rayleigh damping, no active cable) instead of an assembled matrix: a step that
        reuses the stored preconditioner then never forms K, and K is assembled only for a fresh
        factorisation. False: always the assembled matrix.
    precision : {"double", "single"}
        Precision of the default base (PARDISO; SuperLU is always double). ``"single"``: the
        float32 factorisation (:class:`~softsim.solver.linear.pardiso.PardisoSolver`), about a
        third of the solve time of float64, and a preconditioner only: a fresh one also
        preconditions CG on its own matrix (one or two iterations) instead of solving directly,
        and a solve that CG cannot finish even then is solved by a float64 factorisation. The
        CG residuals and the stopping test stay in float64, so every solve meets ``tolerance``.
    """

    name = "pardiso_pcg"

    @staticmethod
    def is_available() -> bool:
        return True

    def __init__(self, base=None, tolerance=1e-8, max_cg_iterations=8, max_age=None, warm_start=True,
                 matrix_free=True, precision="double"):
        if not 0.0 < float(tolerance) < 1.0:
            raise ValueError(f"tolerance must lie in (0, 1), got {tolerance}")
        if int(max_cg_iterations) < 1:
            raise ValueError(f"max_cg_iterations must be >= 1, got {max_cg_iterations}")
        if precision not in ("double", "single"):
            raise ValueError(f"precision must be 'double' or 'single', got {precision!r}")
        self.base = _direct(base, precision)
        self._exact = None
        self.tolerance = float(tolerance)
        self.max_cg_iterations = int(max_cg_iterations)
        self.rule = ReuseRule(0.5, max_age)
        if isinstance(warm_start, (bool, np.bool_)):
            order = 3 if warm_start else None
        else:
            order = int(warm_start)
            if order < 0:
                raise ValueError(f"warm_start must be a bool or an extrapolation order >= 0, got {warm_start}")
        self.warm_start = order is not None
        self.extrapolation_order = order   # None: CG starts from zero
        self.matrix_free = bool(matrix_free)
        self.cg_iterations = 0
        self._patterns = {}   # pattern id -> _SymmetricPattern (the full matrix's pattern)
        self._solutions = {}  # (pattern key, right-hand side column) -> the last solutions, newest first
        self._guesses = {}    # the same key -> the extrapolation the current solve started from
        self._stored_matrix = None   # read-only (pattern key, data, indices, indptr) of the stored factorisation
        self._imported = None        # a restored memory's matrix, factorised when its pattern is next asked for

    def _guess(self, key):
        """The start of CG for this pattern and right-hand-side column: the polynomial
        extrapolation Σ_j (−1)ʲ C(p+1, j+1) d_(j+1) of the last p + 1 solutions d₁, d₂, ... of
        the same pair (p the extrapolation order, lower while fewer are known), or None."""
        if not self.warm_start or key not in self._solutions:
            return None
        history = self._solutions[key]
        p = len(history) - 1
        guess = history[0] * float(comb(p + 1, 1))
        for j in range(1, p + 1):
            guess += (-1.0) ** j * float(comb(p + 1, j + 1)) * history[j]
        self._guesses[key] = guess
        return guess

    def _remember(self, key, solution):
        if self.warm_start:
            if key not in self._solutions and len(self._solutions) >= 16:   # bounded memory
                self._solutions.pop(next(iter(self._solutions)))
            solution = np.array(solution, dtype=np.float64, copy=True)
            solution.setflags(write=False)   # shared with the memory (SimState) as it is
            history = [h for h in self._solutions.get(key, ()) if h.shape == solution.shape]
            guess = self._guesses.pop(key, None)
            if guess is not None and guess.shape == solution.shape and \
                    np.linalg.norm(solution - guess) > 0.5 * np.linalg.norm(solution):
                history = []   # the trajectory turned (a new load, a switch): extrapolate from here on
            self._solutions[key] = tuple([solution] + history[:self.extrapolation_order])

    def _operator(self, K_upper, pattern_id):
        """K (full, symmetric) as an operator for CG, from its upper triangle."""
        pattern = self._patterns.get(pattern_id)
        if pattern is None or not pattern.matches(K_upper):
            if pattern_id is None:
                return _SymmetricOperator(K_upper)
            pattern = self._patterns[pattern_id] = _SymmetricPattern(K_upper)
            if len(self._patterns) > 4:   # bounded memory: the oldest pattern goes
                self._patterns.pop(next(iter(self._patterns)))
        return pattern.operator(K_upper)

    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None, indefinite=False) -> Factorization:
        if indefinite:
            self.rule.invalidate("indefinite")
            fact = self.base.factorize(K_upper, pattern_id, indefinite=True)
            self.rule.store(pattern_id, None)
            self._stored_matrix = None
            return fact
        self._adopt(pattern_id)
        entry = self.rule.reusable(pattern_id)
        if entry is not None:
            return self._turned(_PCGFactorization(self, K_upper, entry[0], pattern_id))
        return self._fresh(K_upper, pattern_id)

    @property
    def solves_operators(self) -> bool:
        """Whether Newton may hand :meth:`factorize_operator` a matrix-free K (``matrix_free``)."""
        return self.matrix_free

    def factorize_operator(self, operator, assemble, pattern_id=None) -> Factorization:
        """As :meth:`factorize` for K given as an operator (``operator @ v``, e.g. a
        :class:`~softsim.solver.problem.HessianOperator`) and ``assemble()``, which returns its
        upper-triangle CSR matrix: called only when a fresh factorisation is due (the rule, or a
        CG solve that needs more than ``max_cg_iterations``), so a step that reuses the stored
        preconditioner never forms K."""
        self._adopt(pattern_id)
        entry = self.rule.reusable(pattern_id)
        if entry is not None:
            return self._turned(_PCGFactorization(self, None, entry[0], pattern_id, operator, assemble))
        return self._fresh(assemble(), pattern_id, operator)

    @property
    def preconditions_only(self) -> bool:
        """Whether the base factorisation is too rough to solve with directly (single precision):
        a fresh one then preconditions CG on its own matrix."""
        return getattr(self.base, "precision", "double") == "single"

    def _fresh(self, K_upper, pattern_id, operator=None):
        fact = self.base.factorize(K_upper, pattern_id)
        self.rule.store(pattern_id, fact, K_upper)
        self._stored_matrix = None if fact.indefinite else \
            (_portable(pattern_id),) + tuple(_read_only(a) for a in (K_upper.data, K_upper.indices, K_upper.indptr))
        if self.preconditions_only and not fact.indefinite:
            return _PCGFactorization(self, K_upper, fact, pattern_id, operator, fresh=True)
        return fact

    def _exact_solver(self):
        """A double-precision direct solver for the rare solve that CG cannot finish even with a
        fresh single-precision preconditioner."""
        if self._exact is None:
            self._exact = _direct(None, "double")
        return self._exact

    def _turned(self, fact):
        """The CG factorisation of a reuse (the warped solver turns its preconditioner here)."""
        return fact

    # ------------------------------------------------------------------ memory (SimState)
    def memory(self) -> dict:
        """What the next solve depends on besides its matrix and right-hand side, as read-only
        arrays (a time integrator keeps them in :attr:`SimState.solver_memory
        <softsim.state.SimState.solver_memory>`): ``solver`` (this solver's name); the matrix of
        the stored preconditioner (``matrix_data``, ``matrix_indices``, ``matrix_indptr``, its
        pattern's free-dof mask ``matrix_pattern``) and the reuse rule's ``age`` and ``pending``
        refactorisation reason; the last solutions CG extrapolates from, per pattern and
        right-hand side column (``history<i>`` (k, n), ``history<i>_pattern``,
        ``history<i>_column``). :meth:`set_memory` puts it back. Patterns without a portable
        key (a free-dof mask) are left out; empty while the solver holds neither a matrix nor a
        solution (then a fresh solver makes the same solves)."""
        stored = self._stored_matrix
        if stored is None and not self._solutions:
            return {}
        out = {"solver": np.array(self.name), "age": np.array(self.rule._age),
               "pending": np.array(self.rule._pending or "")}
        if stored is not None and isinstance(stored[0], bytes):
            out.update(matrix_pattern=np.frombuffer(stored[0], np.uint8), matrix_data=stored[1],
                       matrix_indices=stored[2], matrix_indptr=stored[3])
        i = 0
        for (pattern, column), history in self._solutions.items():
            if isinstance(pattern, bytes):
                out[f"history{i}"] = np.stack(history)
                out[f"history{i}_pattern"] = np.frombuffer(pattern, np.uint8)
                out[f"history{i}_column"] = np.array(column)
                i += 1
        return out

    def set_memory(self, memory):
        """Continue from a :meth:`memory` (e.g. a restored :class:`~softsim.state.SimState`'s
        ``solver_memory``): the next solves are those the solver that wrote it would have made,
        bit for bit. The stored matrix is factorised again when its pattern is next asked for
        (the factorisation is deterministic), unless it is the one held now. An empty memory, or
        another solver's, starts afresh."""
        memory = dict(memory or {})
        mine = str(memory.get("solver", "")) == self.name
        held = self._stored_matrix
        same = mine and held is not None and memory.get("matrix_data") is held[1]
        if not same:
            self.rule._stored = {}
            self._stored_matrix = None
            self._imported = None
        self._solutions, self._guesses = {}, {}
        self.rule._age, self.rule._pending = 0, "first"
        if not mine:
            return
        self.rule._age = int(memory["age"])
        self.rule._pending = str(memory["pending"]) or None
        if "matrix_data" in memory and not same:
            self._imported = (memory["matrix_pattern"].tobytes(), memory["matrix_data"], memory["matrix_indices"],
                              memory["matrix_indptr"], memory)
        i = 0
        while f"history{i}" in memory:
            key = (memory[f"history{i}_pattern"].tobytes(), int(memory[f"history{i}_column"]))
            self._solutions[key] = tuple(_read_only(h) for h in memory[f"history{i}"])
            i += 1

    def _adopt(self, pattern_id):
        """Factorise a restored memory's matrix if ``pattern_id`` is its pattern (a request for
        another pattern would have refactorised anyway: the restored matrix is then dropped)."""
        imported, self._imported = self._imported, None
        if imported is None or _portable(pattern_id) != imported[0]:
            return
        key, data, indices, indptr, memory = imported
        n = len(indptr) - 1
        K = sp.csr_matrix((np.array(data), np.array(indices), np.array(indptr)), shape=(n, n))
        K.has_sorted_indices = True
        fact = self.base.factorize(K, pattern_id)
        if fact.indefinite or fact.solve is None:
            return
        self.rule._stored = {pattern_id: (fact, K)}
        self._stored_matrix = (key, data, indices, indptr)
        self._restored(memory)

    def _restored(self, memory):
        """Put back what a subclass adds to :meth:`memory` once the stored matrix is factorised."""


class WarpedFactorization(Factorization):
    """A stored factorisation of K⁰ turned by node rotations: solve(b) = W K⁰⁻¹ Wᵀ b with
    W = diag(ΔR_v) over the free nodes (ΔR_v = R_v R⁰_vᵀ, the rotation of node v since K⁰ was
    factorised). Positive definite where K⁰ is."""

    negative_eigenvalues = 0

    def __init__(self, factorization, rotations, free):
        self._fact = factorization
        self._R = rotations[np.asarray(free)[::3] // 3]     # (free nodes, 3, 3)

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        n = b.shape[0]
        y = self._fact.solve(_turn(self._R, b.reshape(n // 3, 3, -1), transpose=True).reshape(b.shape))
        return _turn(self._R, np.asarray(y, dtype=np.float64).reshape(n // 3, 3, -1)).reshape(b.shape)


def _turn(R, v, transpose=False):
    """R_v v_v (or R_vᵀ v_v) for every node: R (nodes, 3, 3), v (nodes, 3, k) -> (nodes, 3, k)
    (einsum: several times faster than a batched matmul of 3×3 blocks)."""
    return np.einsum("nji,njk->nik" if transpose else "nij,njk->nik", R, v)


def _relative_turn(rotations, reference):
    """ΔR_v = R_v R⁰_vᵀ for every node, (n, 3, 3): nine sums of three column products (3-4×
    faster than a batched matmul or einsum of 3×3 blocks)."""
    out = np.empty_like(rotations)
    for i in range(3):
        for k in range(3):
            out[:, i, k] = rotations[:, i, 0] * reference[:, k, 0] + rotations[:, i, 1] * reference[:, k, 1] + \
                rotations[:, i, 2] * reference[:, k, 2]
    return out


def _whole_nodes(free) -> bool:
    """Whether the free dofs are whole nodes (3 v, 3 v + 1, 3 v + 2 in order): warping needs it."""
    free = np.asarray(free)
    if len(free) % 3:
        return False
    triples = free.reshape(-1, 3)
    return bool(np.all(triples[:, 0] % 3 == 0) and np.all(triples - triples[:, :1] == np.arange(3)))


class WarpedStaleFactorSolver(StaleFactorSolver):
    """A stale-Hessian Newton whose stored factorisation is turned by the node rotations since it
    was made (see *Warping* in the module docstring; the reuse rule is :class:`ReuseRule`'s).

    Newton records the node rotations at every fresh factorisation (:meth:`record_rotations`)
    and passes the current ones to :meth:`stale`. Where a fixed set leaves part of a node free
    the stored factorisation is used unturned.

    Parameters
    ----------
    base, max_contraction, max_age
        See :class:`StaleFactorSolver`.
    """

    name = "stale_warp"
    warps = True   #: Newton passes node rotations to :meth:`stale` and :meth:`record_rotations`

    def __init__(self, base=None, max_contraction=0.25, max_age=None):
        super().__init__(base, max_contraction, max_age)
        self._reference = None   # node rotations of the stored factorisation, (n, 3, 3)

    def record_rotations(self, rotations):
        """The node rotations (n, 3, 3) of the configuration just factorised."""
        self._reference = np.array(rotations, dtype=np.float64, copy=True)

    def stale(self, pattern_id, rotations=None, free=None):
        """The stored factorisation of ``pattern_id`` turned by ``rotations`` (n, 3, 3, the node
        rotations now) relative to those recorded with it, if the rule allows its reuse; else
        None. ``free``: the free dofs of the pattern (whole nodes)."""
        fact = super().stale(pattern_id)
        if fact is None or rotations is None or self._reference is None or free is None or not _whole_nodes(free):
            return fact
        turn = _relative_turn(rotations, self._reference)
        return WarpedFactorization(fact, turn, free)


class WarpedPreconditionedCG(StalePreconditionedCG):
    """CG on the current matrix, preconditioned by an earlier factorisation turned by the node
    rotations since it was made (registry name ``"warp_pcg"``).

    :class:`StalePreconditionedCG` with the preconditioner W K⁰⁻¹ Wᵀ of :class:`WarpedFactorization`
    instead of K⁰⁻¹: on a body in motion most of the change of K is rotation, which the turn
    undoes, so CG needs fewer iterations and refactorises less often. Every solve is the exact
    Newton step to the relative residual ``tolerance`` (so one iteration per time step is the
    exact one-iteration step to that tolerance); the rule for a fresh factorisation is
    :class:`StalePreconditionedCG`'s (CG needs more than ``max_cg_iterations``, a pattern
    change, an indefinite matrix, ``max_age``).

    Newton tells it the node rotations at the point of every factorisation request
    (:meth:`turn_to`, before ``factorize``); where a fixed set leaves part of a node free the
    stored factorisation is used unturned.

    Parameters
    ----------
    base, tolerance, max_cg_iterations, max_age, warm_start, matrix_free, precision
        See :class:`StalePreconditionedCG`.
    """

    name = "warp_pcg"
    turns_preconditioner = True   #: Newton calls :meth:`turn_to` before every ``factorize``

    def __init__(self, base=None, tolerance=1e-6, max_cg_iterations=8, max_age=None, warm_start=True,
                 matrix_free=True, precision="double"):
        super().__init__(base, tolerance, max_cg_iterations, max_age, warm_start, matrix_free, precision)
        self._now = self._free = self._reference = None

    def turn_to(self, rotations, free):
        """The node rotations (n, 3, 3) at the point of the next ``factorize`` and the free dofs
        of its pattern."""
        self._now = None if rotations is None else np.asarray(rotations, dtype=np.float64)
        self._free = free

    def _turned(self, fact):
        if self._now is not None and self._reference is not None and self._free is not None \
                and _whole_nodes(self._free):
            fact._M = WarpedFactorization(fact._M, _relative_turn(self._now, self._reference), self._free)
        return fact

    def _fresh(self, K_upper, pattern_id, operator=None):
        # a fresh factorisation (also the one a slow CG solve makes): turned from here on
        fact = super()._fresh(K_upper, pattern_id, operator)
        self._reference = None if self._now is None else _read_only(self._now)
        return fact

    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None, indefinite=False) -> Factorization:
        fact = super().factorize(K_upper, pattern_id, indefinite)
        if indefinite:
            self._reference = None if self._now is None else _read_only(self._now)
        return fact

    def memory(self) -> dict:
        """:meth:`StalePreconditionedCG.memory` plus ``reference_rotations`` (n, 3, 3): the node
        rotations at the stored factorisation, which the preconditioner is turned from."""
        out = super().memory()
        if self._reference is not None and "matrix_data" in out:
            out["reference_rotations"] = self._reference
        return out

    def set_memory(self, memory):
        held = self._reference
        super().set_memory(memory)
        if self._stored_matrix is None:   # not the matrix held now: its rotations come with it
            self._reference = None
        else:
            self._reference = held

    def _restored(self, memory):
        rotations = memory.get("reference_rotations")
        self._reference = None if rotations is None else _read_only(rotations)


class FastWarpedPreconditionedCG(WarpedPreconditionedCG):
    """:class:`WarpedPreconditionedCG` with the settings of the fast dynamics step (registry name
    ``"warp_pcg_fast"``): CG to a relative residual of 1e-3 and a single-precision PARDISO
    preconditioner (``precision="single"``; SuperLU in float64 where MKL does not load). On the
    19k-tet beam of ``bench_dynamics.py`` it takes the exact one-iteration step to 0.02 % of the
    tip path at 2.5× its speed (6.1× at 100k tets). ``ImplicitEuler``'s ``linear_solver="auto"``
    for one-iteration steps without constraints or contact. Its preconditioner's matrix and warm
    start are in :meth:`memory`, which an integrator keeps in the scene's state, so a restored run
    repeats the original bit for bit.

    Parameters
    ----------
    base, tolerance, max_cg_iterations, max_age, warm_start, matrix_free, precision
        See :class:`StalePreconditionedCG` (defaults: tolerance 1e-3, precision ``"single"``).
    """

    name = "warp_pcg_fast"

    def __init__(self, base=None, tolerance=1e-3, max_cg_iterations=8, max_age=None, warm_start=True,
                 matrix_free=True, precision="single"):
        super().__init__(base, tolerance, max_cg_iterations, max_age, warm_start, matrix_free, precision)
