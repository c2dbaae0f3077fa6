"""Sparse linear solvers for the Newton systems K dx = b (K symmetric, upper-triangle CSR).

- :mod:`.pardiso` -- :class:`PardisoSolver` (default where MKL is available): Intel MKL PARDISO,
  symbolic analysis reused per sparsity pattern, Cholesky that doubles as the indefiniteness test;
- :mod:`.splu` -- :class:`ScipySolver`: SciPy's SuperLU (fallback);
- :mod:`.cg` -- :class:`CGSolver`: block-Jacobi preconditioned CG in Taichi kernels;
- the reuse names (``"stale"``, ``"stale_warp"``, ``"pardiso_pcg"``, ``"warp_pcg"``,
  ``"warp_pcg_fast"``) are step strategies that are also linear solvers
  (:mod:`softsim.solver.strategy`; their old class names live on in :mod:`.reuse`);
- :mod:`.amg` -- :class:`AMGSolver`: CG preconditioned by algebraic multigrid (pyamg).

:mod:`.base` defines the interface (:class:`Factorization`, :class:`LinearSolver`) and how a
solver signals an indefinite matrix; :mod:`.registry` maps names to solvers
(:func:`make_linear_solver`, :func:`available`, :func:`register_linear_solver`).
"""
from .amg import AMGSolver
from .base import Factorization, LinearSolver
from .cg import CGFactorization, CGSolver
from .pardiso import PardisoSolver
from .registry import available, make_linear_solver, register_linear_solver, unregister_linear_solver
from .reuse import (FastWarpedPreconditionedCG, ReuseRule, StaleFactorSolver, StalePreconditionedCG,
                    WarpedPreconditionedCG, WarpedStaleFactorSolver)
from .splu import ScipySolver

__all__ = ["Factorization", "LinearSolver", "PardisoSolver", "ScipySolver", "CGSolver", "CGFactorization",
           "StaleFactorSolver", "StalePreconditionedCG", "WarpedStaleFactorSolver", "WarpedPreconditionedCG",
           "FastWarpedPreconditionedCG",
           "ReuseRule", "AMGSolver", "make_linear_solver", "available",
           "register_linear_solver", "unregister_linear_solver"]
