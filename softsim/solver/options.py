"""Per-call solver options: what one solve or one time step does differently from the solver's
own settings (``scene.solve_static(options=...)``, ``integrator.step(options=...)``), so callers
never change a solver's attributes and put them back."""
from __future__ import annotations

import dataclasses

from .regularization import MODES


@dataclasses.dataclass(frozen=True)
class SolveOptions:
    """Options of one solve; a field left None keeps the solver's setting.

    Parameters
    ----------
    max_iterations : int or None
        Most Newton iterations of the solve (of each load increment).
    tolerance : float or None
        Relative residual at which Newton stops (see :class:`~softsim.solver.newton.Newton`).
    hessian : {"auto", "exact", "projected", "shift"} or None
        The :class:`~softsim.solver.regularization.Regularization` mode.
    regularize_first_iteration : bool or None
        Regularise at once in the first iteration (a warm start known to be off equilibrium).
    strategy : StepStrategy, str, linear solver or None
        The step strategy of the solve (:func:`~softsim.solver.strategy.make_step_strategy`); a
        time integrator passes its per-step choice here.
    load_stepping : bool or None
        Whether a static solve that fails retries in load increments (False: one Newton solve,
        its failure raised).
    watchdog_steps : int or None
        Relaxed full steps of the watchdog line search (:class:`~softsim.solver.newton.Newton`;
        0: the monotone backtracking search).
    """

    max_iterations: int | None = None
    tolerance: float | None = None
    hessian: str | None = None
    regularize_first_iteration: bool | None = None
    strategy: object = None
    load_stepping: bool | None = None
    watchdog_steps: int | None = None

    def __post_init__(self):
        if self.max_iterations is not None and int(self.max_iterations) < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")
        if self.tolerance is not None and not float(self.tolerance) >= 0.0:
            raise ValueError(f"tolerance must be >= 0, got {self.tolerance}")
        if self.watchdog_steps is not None and int(self.watchdog_steps) < 0:
            raise ValueError(f"watchdog_steps must be >= 0, got {self.watchdog_steps}")
        if self.hessian is not None and self.hessian not in MODES:
            raise ValueError(f"hessian must be one of {', '.join(map(repr, MODES))}, got {self.hessian!r}")

    @classmethod
    def of(cls, options) -> "SolveOptions":
        """``options`` as a :class:`SolveOptions`: None (no change), a SolveOptions, or a dict of
        its fields (an unknown key is an error naming it)."""
        if options is None:
            return _NONE
        if isinstance(options, cls):
            return options
        if isinstance(options, dict):
            names = {f.name for f in dataclasses.fields(cls)}
            unknown = sorted(set(options) - names)
            if unknown:
                raise TypeError(f"unknown solve option(s) {', '.join(map(repr, unknown))}; expected "
                                f"{', '.join(sorted(names))}")
            return cls(**options)
        raise TypeError(f"options must be a SolveOptions, a dict or None, got {type(options).__name__}")

    def merged(self, **defaults) -> "SolveOptions":
        """These options with the fields left None taken from ``defaults``."""
        return dataclasses.replace(self, **{k: v for k, v in defaults.items() if getattr(self, k) is None})


_NONE = SolveOptions()
