"""Conjugate gradients preconditioned by algebraic multigrid (pyamg smoothed aggregation).

:class:`AMGSolver` (registry name ``"amg"``) builds a smoothed-aggregation hierarchy of K
(pyamg, 3×3 blocks, the three translations per vertex as the near-null space: the solver sees
only the matrix, not the vertex coordinates, so the rotations are not in it) and solves
K x = b by CG with one V-cycle per iteration, to a relative residual ``tolerance``. The
hierarchy is kept per sparsity pattern and reused for later matrices (a stale preconditioner)
until a solve needs more than ``rebuild_factor`` times the iterations of the first solve after
the last build; then it is rebuilt from the current matrix.

It needs a positive-definite matrix: a non-positive diagonal entry is reported at
``factorize`` (``negative_eigenvalues = 1``, as :class:`~softsim.solver.linear.cg.CGSolver`
does); a direction of non-positive curvature met by CG raises
:class:`~softsim.errors.SolverDivergedError`.
"""
import numpy as np
import scipy.sparse as sp

from ...errors import SolverDivergedError
from .base import Factorization
from ..strategy.cg_solve import SymmetricOperator as _SymmetricOperator
from ..strategy.cg_solve import pcg as _pcg


class _AMGFactorization(Factorization):
    negative_eigenvalues = None

    def __init__(self, solver, A, hierarchy, entry):
        self._solver, self._A, self._hierarchy, self._entry = solver, A, hierarchy, entry
        self.iterations = []

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        if b.ndim == 2:
            return np.column_stack([self.solve(b[:, j]) for j in range(b.shape[1])]) if b.shape[1] else \
                np.zeros((b.shape[0], 0))
        s = self._solver
        M = self._hierarchy.aspreconditioner(cycle="V")
        out = _pcg(self._A, M.matvec, b, s.tolerance, s.max_iterations)
        if out is None:
            raise SolverDivergedError(f"AMG-preconditioned CG did not reach relative residual {s.tolerance:.1e} "
                                      f"in {s.max_iterations} iterations (or the matrix is not positive definite)")
        x, its = out
        self.iterations.append(its)
        s.total_iterations += its
        entry = self._entry
        if entry["reference"] is None:
            entry["reference"] = max(its, 1)
        elif its > s.rebuild_factor * entry["reference"]:
            entry["stale"] = True   # rebuild the hierarchy from the next matrix
        return x


class AMGSolver:
    """CG preconditioned by a smoothed-aggregation AMG V-cycle (pyamg).

    Parameters
    ----------
    tolerance : float
        Relative residual ‖b − K x‖/‖b‖ of every solve.
    max_iterations : int
        CG iterations before :class:`~softsim.errors.SolverDivergedError`.
    rebuild_factor : float
        The hierarchy is rebuilt when a solve needs more than this times the iterations of the
        first solve after the last build.
    """

    name = "amg"

    @staticmethod
    def is_available() -> bool:
        try:
            import pyamg  # noqa: F401
        except ImportError:
            return False
        return True

    def __init__(self, tolerance=1e-8, max_iterations=2000, rebuild_factor=1.5):
        if not 0.0 < float(tolerance) < 1.0:
            raise ValueError(f"AMG tolerance must lie in (0, 1), got {tolerance}")
        import pyamg  # noqa: F401  (ImportError where pyamg is missing)
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.rebuild_factor = float(rebuild_factor)
        self.total_iterations = 0
        self.builds = 0
        self._entries = {}

    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None, indefinite=False) -> Factorization:
        """Keep K and, if needed, (re)build the hierarchy. ``indefinite`` is accepted for interface
        compatibility; the solver still assumes K positive definite."""
        import pyamg
        diag = K_upper.diagonal()
        if not np.all(np.isfinite(K_upper.data)):
            raise SolverDivergedError("AMG: matrix has non-finite entries")
        if np.any(diag <= 0):
            f = Factorization()
            f.negative_eigenvalues = 1
            f.solve = None
            return f
        entry = self._entries.get(pattern_id)
        if entry is None or entry["stale"] or entry["n"] != K_upper.shape[0]:
            full = (K_upper + sp.triu(K_upper, 1).T).tocsr()
            n = full.shape[0]
            blocks = n % 3 == 0
            B = np.kron(np.ones((n // 3, 1)), np.eye(3)) if blocks else np.ones((n, 1))
            hierarchy = pyamg.smoothed_aggregation_solver(full.tobsr(blocksize=(3, 3)) if blocks else full, B=B,
                                                          symmetry="symmetric", max_coarse=500)
            entry = {"hierarchy": hierarchy, "reference": None, "stale": False, "n": n}
            self._entries = {pattern_id: entry}
            self.builds += 1
        return _AMGFactorization(self, _SymmetricOperator(K_upper), entry["hierarchy"], entry)
