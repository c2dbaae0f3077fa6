"""Solvers: quasi-static Newton, implicit Euler dynamics, and their linear solvers."""
from .implicit import ImplicitEuler
from .linear import make_linear_solver
from .newton import Newton
from .result import SolveResult
from .static import StaticSolver

__all__ = ["StaticSolver", "ImplicitEuler", "Newton", "SolveResult", "make_linear_solver"]
