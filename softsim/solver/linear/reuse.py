"""The reuse solvers' old names, kept so that code written for them keeps working: they are now
step strategies (:mod:`softsim.solver.strategy`) and their presets.

==============================  ============================================================
old name                        now
==============================  ============================================================
``StaleFactorSolver``           :class:`~softsim.solver.strategy.StaleNewton`
``WarpedStaleFactorSolver``     :func:`~softsim.solver.strategy.stale_warp` (a preset)
``StalePreconditionedCG``       :class:`~softsim.solver.strategy.PreconditionedCG`
``WarpedPreconditionedCG``      :func:`~softsim.solver.strategy.warp_pcg` (a preset)
``FastWarpedPreconditionedCG``  :func:`~softsim.solver.strategy.warp_pcg_fast` (a preset)
``ReuseRule``                   :class:`softsim.solver.strategy.ReuseRule`
==============================  ============================================================

Each old name takes the arguments it took (a preset returns an instance of its class).
"""
from ..strategy.cg_solve import PCGFactorization as _PCGFactorization  # noqa: F401
from ..strategy.cg_solve import SymmetricOperator as _SymmetricOperator  # noqa: F401
from ..strategy.cg_solve import SymmetricPattern as _SymmetricPattern  # noqa: F401
from ..strategy.krylov import PreconditionedCG as StalePreconditionedCG
from ..strategy.preconditioner import WarpedFactorization
from ..strategy.presets import stale_warp as WarpedStaleFactorSolver
from ..strategy.presets import warp_pcg as WarpedPreconditionedCG
from ..strategy.presets import warp_pcg_fast as FastWarpedPreconditionedCG
from ..strategy.rule import ReuseRule
from ..strategy.stale import StaleNewton as StaleFactorSolver

__all__ = ["StaleFactorSolver", "WarpedStaleFactorSolver", "StalePreconditionedCG", "WarpedPreconditionedCG",
           "FastWarpedPreconditionedCG", "ReuseRule", "WarpedFactorization"]
