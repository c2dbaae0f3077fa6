"""Step strategies: how Newton's KKT step is solved (:mod:`.base`: the protocol).

- :class:`DirectStrategy` (:mod:`.direct`): a fresh, regularised factorisation every iteration
  (exact / projected / shift, :mod:`softsim.solver.regularization`);
- :class:`StaleNewton` (:mod:`.stale`): reuse an earlier factorisation while the iterations
  contract (:class:`ReuseRule`), optionally turned by node rotations;
- :class:`PreconditionedCG` (:mod:`.krylov`): CG on the current matrix preconditioned by a stored
  factorisation (:mod:`.preconditioner`), optionally turned by node rotations.

The registry names ``"stale"``, ``"stale_warp"``, ``"pardiso_pcg"``, ``"warp_pcg"`` and
``"warp_pcg_fast"`` are presets of these (:mod:`.presets`); any other linear solver is used by
the direct strategy (:func:`make_step_strategy`).
"""
from .base import StepContext, StepStrategy, StrategyBase
from .direct import DirectStrategy
from .krylov import PreconditionedCG
from .preconditioner import StoredFactorization, WarpedFactorization
from .presets import PRESETS, stale_warp, warp_pcg, warp_pcg_fast
from .rule import ReuseRule
from .stale import StaleNewton

__all__ = ["StepContext", "StepStrategy", "StrategyBase", "DirectStrategy", "StaleNewton", "PreconditionedCG",
           "StoredFactorization", "WarpedFactorization", "ReuseRule", "PRESETS", "stale_warp", "warp_pcg",
           "warp_pcg_fast", "make_step_strategy"]


def make_step_strategy(spec="auto"):
    """The step strategy of ``spec``: a strategy object as it is; a registry name or a linear
    solver object otherwise (:func:`~softsim.solver.linear.make_linear_solver`), used as it is
    where that is a strategy (the reuse presets) and by a :class:`DirectStrategy` otherwise."""
    if isinstance(spec, StepStrategy):
        return spec
    from ..linear import make_linear_solver
    solver = make_linear_solver(spec)
    return solver if isinstance(solver, StepStrategy) else DirectStrategy(solver)
