"""Quasi-static equilibrium (SOFA's StaticSolver): Newton on the total potential energy with
load stepping when the full load does not converge, warm-started from the current positions."""
import time

import numpy as np

from ..errors import InvertedElementError, SolverDivergedError
from ..state import Control
from .newton import Newton
from .options import SolveOptions
from .result import SolveResult


class StaticSolver:
    """Solve for static equilibrium of a scene.

    Parameters
    ----------
    scene : Scene
    tolerance : float
        Relative residual of the equilibrium equations (default 1e-8); see
        :class:`~softsim.solver.newton.Newton` for the force scale it is relative to. Tolerances
        down to 1e-10 are met by the relative residual itself on small and large loads; a smaller
        one is met at the round-off floor of the elastic forces
        (:func:`~softsim.solver.newton.roundoff_force`).
    max_iterations : int
        Newton iterations per load step before the step counts as failed.
    linear_solver : {"auto", "pardiso", "splu"}
    hessian : {"auto", "exact", "projected", "shift"}
        See :class:`~softsim.solver.newton.Newton`.
    max_load_halvings : int
        How often a failed load increment may be halved before
        :class:`~softsim.errors.SolverDivergedError` is raised.
    watchdog_steps : int
        Relaxed full steps the line search may take before it must show Armijo's decrease
        (:class:`~softsim.solver.newton.Newton`'s watchdog; default 0: the monotone line search).
        2 brings an elastic body bent far by a load from rest to full-step Newton's iteration
        count (a cantilever at 8 g: 6 instead of 11 iterations on 22k tets); on the inchworm's
        cable and contact solves it was measured to cost iterations (+5 % to +20 %), hence off by
        default. ``Scene(..., watchdog_steps=2)`` turns it on for a scene, the solve option
        ``watchdog_steps`` for one solve.
    """

    def __init__(self, scene, tolerance=1e-8, max_iterations=30, linear_solver="auto", hessian="auto",
                 max_load_halvings=6, watchdog_steps=0):
        self.scene = scene
        self.newton = Newton(scene, tolerance=tolerance, max_iterations=max_iterations,
                             linear_solver=linear_solver, hessian=hessian, watchdog_steps=watchdog_steps)
        self.max_load_halvings = int(max_load_halvings)

    def solve(self, where: str = "", options=None) -> SolveResult:
        """Equilibrium at the components' current settings; commits them on success.

        ``options`` (:class:`~softsim.solver.options.SolveOptions` or a dict of its fields):
        this solve's Newton options (``max_iterations``, ``tolerance``, ``hessian``,
        ``regularize_first_iteration``, ``strategy``, ``watchdog_steps``) and ``load_stepping`` (False: a failed
        Newton solve raises instead of retrying in load increments)."""
        t0 = time.perf_counter()
        # a term may take over the start (the contact barrier: a start on or behind an obstacle
        # is said at once; a free body out of contact settles first, softsim.contact.settle)
        settler = next((t for t in self.scene.energy_terms() if hasattr(t, "settle_static_solve")), None)
        if settler is None:
            result = self._solve(where, options)
        else:
            result = settler.settle_static_solve(self.scene, lambda: self._solve(where, options), where)
        self.scene.commit()
        result.time = time.perf_counter() - t0
        return result

    def _solve(self, where, options):
        """One Newton solve, retried in load increments where it fails (no commit)."""
        start = self.scene.snapshot()
        try:
            return self._minimize(where, options)
        except (SolverDivergedError, InvertedElementError) as first_failure:
            if SolveOptions.of(options).load_stepping is False:
                raise
            return self._load_stepping(start, where, first_failure, options)

    def _minimize(self, where, options):
        """One Newton solve (with ``options`` where given)."""
        return self.newton.minimize(where) if options is None else self.newton.minimize(where, options)

    def _load_stepping(self, start, where, first_failure, options=None):
        """Retry from ``start`` (a :meth:`Scene.snapshot`) in load increments: every component's
        change since the last commit is applied in fractions, each increment warm-started from
        the last converged one; a failed increment is undone (positions and multipliers) and
        halved."""
        scene = self.scene
        history = list(getattr(first_failure, "residual_history", []))
        total = SolveResult(load_steps=0)
        done, step, halvings = 0.0, 0.5, 0
        scene.restore(start)
        # the one ramp: Control.lerp from the committed to the requested control
        committed, requested = scene.control("committed"), scene.control("requested")
        while done < 1.0:
            target = min(1.0, done + step)
            scene.set_control(Control.lerp(committed, requested, target), "applied")
            saved = scene.snapshot()
            try:
                r = self._minimize(where, options)
            except (SolverDivergedError, InvertedElementError) as exc:
                history += list(getattr(exc, "residual_history", []))
                scene.restore(saved)
                halvings += 1
                if halvings > self.max_load_halvings:
                    scene.set_control(Control.lerp(committed, requested, done), "applied")
                    raise SolverDivergedError(
                        f"{where}no convergence even with load increments of {step:.3g} "
                        f"(reached {done:.1%} of the load): {exc}", history) from exc
                step *= 0.5
                continue
            total.iterations += r.iterations
            total.projected_iterations += r.projected_iterations
            total.factorizations += r.factorizations
            total.reused_factorizations += r.reused_factorizations
            total.relaxed_steps += r.relaxed_steps
            total.watchdog_returns += r.watchdog_returns
            total.residual_history += r.residual_history
            total.load_steps += 1
            total.energy, total.multipliers, total.converged = r.energy, r.multipliers, True
            done = target
            step = min(1.0, step * 1.5)
        return total
