"""Sparse linear solvers for the Newton systems K dx = b (K symmetric, upper-triangle CSR).

- :mod:`.pardiso` -- :class:`PardisoSolver` (default where MKL is available): Intel MKL PARDISO,
  symbolic analysis reused per sparsity pattern, Cholesky that doubles as the indefiniteness test;
- :mod:`.splu` -- :class:`ScipySolver`: SciPy's SuperLU (fallback);
- :mod:`.cg` -- :class:`CGSolver`: block-Jacobi preconditioned CG in Taichi kernels.

:mod:`.base` defines the interface (:class:`Factorization`, :class:`LinearSolver`) and how a
solver signals an indefinite matrix; :mod:`.registry` maps names to solvers
(:func:`make_linear_solver`, :func:`available`, :func:`register_linear_solver`).
"""
from .base import Factorization, LinearSolver
from .cg import CGFactorization, CGSolver
from .pardiso import PardisoSolver
from .registry import available, make_linear_solver, register_linear_solver, unregister_linear_solver
from .splu import ScipySolver

__all__ = ["Factorization", "LinearSolver", "PardisoSolver", "ScipySolver", "CGSolver", "CGFactorization",
           "make_linear_solver", "available", "register_linear_solver", "unregister_linear_solver"]
