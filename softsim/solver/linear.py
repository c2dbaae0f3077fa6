"""Sparse linear solvers for the Newton systems K dx = b (K symmetric, upper-triangle CSR).

- :class:`PardisoSolver` (default where MKL is available): Intel MKL PARDISO through pypardiso
  in symmetric-indefinite mode (mtype −2). The symbolic analysis (phase 11) runs once per
  sparsity pattern and is reused; each Newton iteration only refactorises (phase 22). The
  factorisation reports the matrix inertia, so an indefinite Hessian is detected for free.
- :class:`ScipySolver`: SciPy's SuperLU on the full symmetric matrix (fallback; slower, and it
  detects indefiniteness by the curvature of the solution instead of the inertia).
"""
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SolverDivergedError


class Factorization:
    """Result of :meth:`factorize`: ``solve(b)`` and ``negative_eigenvalues`` (or None)."""

    negative_eigenvalues = None

    def solve(self, b):
        raise NotImplementedError


class PardisoSolver:
    """MKL PARDISO, symmetric indefinite, with symbolic analysis reused per pattern."""

    name = "pardiso"

    def __init__(self):
        import pypardiso  # noqa: F401  (raises ImportError where MKL is missing)
        from pypardiso.pardiso_wrapper import PyPardisoSolver
        self._cls = PyPardisoSolver
        self._solvers = {}

    def factorize(self, K_upper: sp.csr_matrix, pattern_id) -> Factorization:
        solver = self._solvers.get(pattern_id)
        if solver is None:
            solver = self._cls(mtype=-2)
            solver.set_iparm(1, 1)    # use the settings below, not PARDISO's defaults
            solver.set_iparm(2, 2)    # nested-dissection ordering (METIS)
            solver.set_iparm(10, 8)   # pivot perturbation 1e-8
            solver.set_iparm(21, 1)   # Bunch-Kaufman 1x1 and 2x2 pivoting (symmetric indefinite)
            solver.set_phase(11)
            solver._check_A(K_upper)
            solver._call_pardiso(K_upper, np.zeros((K_upper.shape[0], 1)))
            self._solvers[pattern_id] = solver
        solver._check_A(K_upper)
        solver.set_phase(22)
        try:
            solver._call_pardiso(K_upper, np.zeros((K_upper.shape[0], 1)))
        except Exception as exc:  # PyPardisoError
            raise SolverDivergedError(f"PARDISO factorisation failed: {exc}") from exc
        f = Factorization()
        f.negative_eigenvalues = int(solver.get_iparm(23))
        f.perturbed_pivots = int(solver.get_iparm(14))

        def solve(b, solver=solver, K=K_upper):
            solver.set_phase(33)
            return solver._call_pardiso(K, np.asfortranarray(b, dtype=np.float64))

        f.solve = solve
        return f


class ScipySolver:
    """SciPy SuperLU on the full symmetric matrix."""

    name = "splu"

    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None) -> Factorization:
        K = (K_upper + sp.triu(K_upper, 1).T).tocsc()
        try:
            lu = spla.splu(K, permc_spec="MMD_AT_PLUS_A")
        except RuntimeError as exc:
            raise SolverDivergedError(f"SuperLU factorisation failed: {exc}") from exc
        f = Factorization()
        f.solve = lu.solve
        f.perturbed_pivots = 0
        return f


def make_linear_solver(name: str = "auto"):
    """``"auto"`` (PARDISO if available, else SuperLU), ``"pardiso"``, ``"splu"`` or ``"cg"``
    (block-Jacobi preconditioned CG in Taichi kernels, :mod:`softsim.solver.cg`)."""
    if name in ("auto", "pardiso"):
        try:
            return PardisoSolver()
        except (ImportError, OSError):
            if name == "pardiso":
                raise
    if name in ("auto", "splu", "scipy"):
        return ScipySolver()
    if name == "cg":
        from .cg import CGSolver
        return CGSolver()
    raise ValueError(f"unknown linear solver {name!r}; expected 'auto', 'pardiso', 'splu' or 'cg'")
