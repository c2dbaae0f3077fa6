"""Solvers: quasi-static Newton, implicit Euler dynamics, their step strategies and linear solvers."""
from .linear import make_linear_solver  # first: the step strategies build on the linear solvers' base
from .implicit import ImplicitEuler, InaccurateStepWarning
from .newton import Newton
from .options import SolveOptions
from .result import SolveResult
from .static import StaticSolver
from .strategy import StepStrategy, make_step_strategy

__all__ = ["StaticSolver", "ImplicitEuler", "InaccurateStepWarning", "Newton", "SolveResult", "SolveOptions", "StepStrategy",
           "make_linear_solver", "make_step_strategy"]
