"""The Krylov strategy: every Newton step is solved by CG on the current matrix, preconditioned by
the stored factorisation of an earlier one (optionally turned by the node rotations since).

``factorize(K)`` factorises K exactly the first time (and whenever the
:class:`~.rule.ReuseRule` or a slow CG asks for it); otherwise it returns a factorisation whose
``solve`` runs CG on K preconditioned by the stored factorisation, to a relative residual
``tolerance`` (one triangular solve per CG iteration); it refactorises when CG needs more than
``max_cg_iterations``. The solution is the exact-Newton step to that tolerance. Indefiniteness of
K is detected by a fresh factorisation only (when CG meets negative curvature, or needs more than
``max_cg_iterations``); Newton then redoes the iteration with the projected Hessian
(:meth:`~.base.StrategyBase.recover`).

With ``warp`` the preconditioner is W K⁰⁻¹ Wᵀ (:mod:`.preconditioner`): on a body in motion most
of the change of K is rotation, which the turn undoes, so CG needs fewer iterations and
refactorises less often. The registry's presets (``"pardiso_pcg"``, ``"warp_pcg"``,
``"warp_pcg_fast"``: :mod:`.presets`) are this class with settings.
"""
from math import comb

import numpy as np
import scipy.sparse as sp

from ..linear.base import Factorization
from .base import StrategyBase
from .cg_solve import PCGFactorization, SymmetricOperator, SymmetricPattern, portable
from .preconditioner import StoredFactorization, StoresFactorization, direct_solver, node_rotations, read_only
from .rule import ReuseRule


class PreconditionedCG(StoresFactorization, StrategyBase):
    """CG on the current matrix, preconditioned by the factorisation of an earlier one (see the
    module docstring); a step strategy and a linear solver.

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
        See :class:`~.rule.ReuseRule`.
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
        Give K as the terms' Hessian-vector products (:meth:`factorize_operator`, where every term
        of the problem has them: linear tets, inertia, Rayleigh damping, no active cable) instead
        of an assembled matrix: a step that reuses the stored preconditioner then never forms K,
        and K is assembled only for a fresh factorisation. False: always the assembled matrix.
    precision : {"double", "single"}
        Precision of the default base (PARDISO; SuperLU is always double). ``"single"``: the
        float32 factorisation (:class:`~softsim.solver.linear.pardiso.PardisoSolver`), about a
        third of the solve time of float64, and a preconditioner only: a fresh one also
        preconditions CG on its own matrix (one or two iterations) instead of solving directly,
        and a solve that CG cannot finish even then is solved by a float64 factorisation. The
        CG residuals and the stopping test stay in float64, so every solve meets ``tolerance``.
    warp : bool
        Turn the stored preconditioner by the node rotations since it was made.
    name : str or None
        The registry name (default ``"pardiso_pcg"``, ``"warp_pcg"`` with ``warp``); it also
        marks the :meth:`memory` as this strategy's.
    """

    @staticmethod
    def is_available() -> bool:
        return True

    def __init__(self, base=None, tolerance=1e-8, max_cg_iterations=8, max_age=None, warm_start=True,
                 matrix_free=True, precision="double", warp=False, name=None):
        if not 0.0 < float(tolerance) < 1.0:
            raise ValueError(f"tolerance must lie in (0, 1), got {tolerance}")
        if int(max_cg_iterations) < 1:
            raise ValueError(f"max_cg_iterations must be >= 1, got {max_cg_iterations}")
        if precision not in ("double", "single"):
            raise ValueError(f"precision must be 'double' or 'single', got {precision!r}")
        self.stored = StoredFactorization(base, ReuseRule(0.5, max_age), warp, precision)
        self.name = name or ("warp_pcg" if warp else "pardiso_pcg")
        self._exact = None
        self.tolerance = float(tolerance)
        self.max_cg_iterations = int(max_cg_iterations)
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
        self._patterns = {}   # pattern id -> SymmetricPattern (the full matrix's pattern)
        self._solutions = {}  # (pattern key, right-hand side column) -> the last solutions, newest first
        self._guesses = {}    # the same key -> the extrapolation the current solve started from
        self._stored_matrix = None   # read-only (pattern key, data, indices, indptr) of the stored factorisation
        self._imported = None        # a restored memory's matrix, factorised when its pattern is next asked for
        self._now = self._free = None   # node rotations at the next factorize and its pattern's free dofs

    # ------------------------------------------------------------------ step strategy
    def factorization(self, context, x, T, active, iteration):
        return self.factorize_step(context, x, T, active, iteration), False

    def factorize_step(self, context, x, T, active, iteration, regularize=False):
        p = context.problem
        if self.warp:   # the preconditioner is turned to the rotations at x
            self.turn_to(node_rotations(p), p.pattern.free)
        attempt = (lambda: self._operator_factorization(p, x, T, active)) if self.matrix_free else None
        return context.fresh(self, x, T, active, iteration, regularize, attempt)

    def _operator_factorization(self, problem, x, T, active):
        """K as products, assembled only where the solver refactorises (None where a term can
        only be assembled)."""
        operator = problem.hessian_operator(x, T, active)
        if operator is None:
            return None
        return self.factorize_operator(operator, lambda: problem.matrix(problem.assemble(x, T, active)),
                                       problem.pattern.id)

    def invalidate(self, reason="requested"):
        self.rule.invalidate(reason)

    # ------------------------------------------------------------------ linear solver
    def turn_to(self, rotations, free):
        """The node rotations (n, 3, 3) at the point of the next ``factorize`` and the free dofs
        of its pattern (a warped preconditioner is turned by them)."""
        self._now = None if rotations is None else np.asarray(rotations, dtype=np.float64)
        self._free = free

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
            solution.setflags(write=False)   # shared with the memory (checkpoint) as it is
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
                return SymmetricOperator(K_upper)
            pattern = self._patterns[pattern_id] = SymmetricPattern(K_upper)
            if len(self._patterns) > 4:   # bounded memory: the oldest pattern goes
                self._patterns.pop(next(iter(self._patterns)))
        return pattern.operator(K_upper)

    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None, indefinite=False) -> Factorization:
        if indefinite:
            self.rule.invalidate("indefinite")
            fact = self.base.factorize(K_upper, pattern_id, indefinite=True)
            self.rule.store(pattern_id, None)
            self._stored_matrix = None
            self.stored.record(self._now)
            return fact
        self._adopt(pattern_id)
        entry = self.rule.reusable(pattern_id)
        if entry is not None:
            return self._turned(PCGFactorization(self, K_upper, entry[0], pattern_id))
        return self._fresh(K_upper, pattern_id)

    def factorize_operator(self, operator, assemble, pattern_id=None) -> Factorization:
        """As :meth:`factorize` for K given as an operator (``operator @ v``, e.g. a
        :class:`~softsim.solver.problem.HessianOperator`) and ``assemble()``, which returns its
        upper-triangle CSR matrix: called only when a fresh factorisation is due (the rule, or a
        CG solve that needs more than ``max_cg_iterations``), so a step that reuses the stored
        preconditioner never forms K."""
        self._adopt(pattern_id)
        entry = self.rule.reusable(pattern_id)
        if entry is not None:
            return self._turned(PCGFactorization(self, None, entry[0], pattern_id, operator, assemble))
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
            (portable(pattern_id),) + tuple(read_only(a) for a in (K_upper.data, K_upper.indices, K_upper.indptr))
        self.stored.record(self._now)   # a fresh factorisation (also a slow CG solve's): turned from here on
        if self.preconditions_only and not fact.indefinite:
            return PCGFactorization(self, K_upper, fact, pattern_id, operator, fresh=True)
        return fact

    def _exact_solver(self):
        """A double-precision direct solver for the rare solve that CG cannot finish even with a
        fresh single-precision preconditioner."""
        if self._exact is None:
            self._exact = direct_solver(None, "double")
        return self._exact

    def _turned(self, fact):
        """The CG factorisation of a reuse, its preconditioner turned where this strategy warps."""
        fact._M = self.stored.turned(fact._M, self._now, self._free)
        return fact

    # ------------------------------------------------------------------ memory
    def memory(self) -> dict:
        """What the next solve depends on besides its matrix and right-hand side, as read-only
        arrays (a time integrator keeps them in its checkpoint): ``solver`` (this strategy's
        name); the matrix of the stored preconditioner (``matrix_data``, ``matrix_indices``,
        ``matrix_indptr``, its pattern's free-dof mask ``matrix_pattern``), where it warps the
        node rotations it is turned from (``reference_rotations`` (n, 3, 3)), and the reuse
        rule's ``age`` and ``pending`` refactorisation reason; the last solutions CG extrapolates
        from, per pattern and right-hand side column (``history<i>`` (k, n),
        ``history<i>_pattern``, ``history<i>_column``). :meth:`set_memory` puts it back. Patterns
        without a portable key (a free-dof mask) are left out; empty while the strategy holds
        neither a matrix nor a solution (then a fresh one makes the same solves)."""
        stored, reference = self._stored_matrix, self.stored.reference
        if self._imported is not None:   # restored, not factorised yet: the restored matrix
            stored, reference = self._imported[:4], self._imported[4].get("reference_rotations")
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
        if self.warp and reference is not None and "matrix_data" in out:
            out["reference_rotations"] = reference
        return out

    def set_memory(self, memory):
        """Continue from a :meth:`memory`: the next solves are those the strategy that wrote it
        would have made, bit for bit. The stored matrix is factorised again when its pattern is
        next asked for (the factorisation is deterministic), unless it is the one held now. An
        empty memory, or another strategy's, starts afresh."""
        memory = dict(memory or {})
        mine = str(memory.get("solver", "")) == self.name
        held = self._stored_matrix
        same = mine and held is not None and memory.get("matrix_data") is held[1]
        if not same:
            self.rule._stored = {}
            self._stored_matrix = None
            self._imported = None
            self.stored.record(None)   # not the matrix held now: its rotations come with it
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
            self._solutions[key] = tuple(read_only(h) for h in memory[f"history{i}"])
            i += 1

    def _adopt(self, pattern_id):
        """Factorise a restored memory's matrix if ``pattern_id`` is its pattern (a request for
        another pattern would have refactorised anyway: the restored matrix is then dropped)."""
        imported, self._imported = self._imported, None
        if imported is None or portable(pattern_id) != imported[0]:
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
        rotations = memory.get("reference_rotations")
        self.stored.record(None if rotations is None else rotations)
