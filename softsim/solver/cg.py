"""Deprecated alias of :mod:`softsim.solver.linear.cg` (the Taichi PCG moved into the linear-solver
package); kept for one release."""
import warnings

from .linear.cg import *  # noqa: F401,F403
from .linear.cg import CGFactorization, CGSolver, _Workspace  # noqa: F401

warnings.warn("softsim.solver.cg is deprecated; import softsim.solver.linear.cg (or "
              "softsim.solver.linear.CGSolver) instead", DeprecationWarning, stacklevel=2)
