"""The direct strategy: a fresh, regularised factorisation of the exact Hessian every iteration."""
from .base import StrategyBase


class DirectStrategy(StrategyBase):
    """Newton with a fresh factorisation of K every iteration, made factorisable by the solve's
    :class:`~softsim.solver.regularization.Regularization` (exact / projected / shift / auto).

    Parameters
    ----------
    linear : LinearSolver
        The solver that factorises (PARDISO, SuperLU, CG, AMG, or any registered one).
    """

    def __init__(self, linear):
        if not callable(getattr(linear, "factorize", None)):
            raise TypeError(f"a direct strategy needs a linear solver with factorize(), got {type(linear).__name__}")
        self._linear = linear

    @property
    def linear(self):
        return self._linear

    @property
    def name(self) -> str:
        return getattr(self._linear, "name", type(self._linear).__name__)

    def factorization(self, context, x, T, active, iteration):
        return self.factorize_step(context, x, T, active, iteration), False
