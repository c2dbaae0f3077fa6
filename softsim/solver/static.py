"""Quasi-static equilibrium (SOFA's StaticSolver): Newton on the total potential energy with
load stepping when the full load does not converge, warm-started from the current positions."""
import time

import numpy as np

from ..errors import InvertedElementError, SolverDivergedError
from .newton import Newton
from .result import SolveResult


class StaticSolver:
    """Solve for static equilibrium of a scene.

    Parameters
    ----------
    scene : Scene
    tolerance : float
        Relative residual of the equilibrium equations (default 1e-8).
    max_iterations : int
        Newton iterations per load step before the step counts as failed.
    linear_solver : {"auto", "pardiso", "splu"}
    hessian : {"auto", "exact", "projected"}
        See :class:`~softsim.solver.newton.Newton`.
    max_load_halvings : int
        How often a failed load increment may be halved before
        :class:`~softsim.errors.SolverDivergedError` is raised.
    """

    def __init__(self, scene, tolerance=1e-8, max_iterations=30, linear_solver="auto", hessian="auto",
                 max_load_halvings=6):
        self.scene = scene
        self.newton = Newton(scene, tolerance=tolerance, max_iterations=max_iterations,
                             linear_solver=linear_solver, hessian=hessian)
        self.max_load_halvings = int(max_load_halvings)

    def solve(self, where: str = "") -> SolveResult:
        """Equilibrium at the components' current settings; commits them on success."""
        t0 = time.perf_counter()
        comps = self.scene.components
        start = self.scene.body.positions
        start_multipliers = [(c, getattr(c, "multiplier", None), getattr(c, "active", None)) for c in comps]
        try:
            result = self.newton.minimize(where)
        except (SolverDivergedError, InvertedElementError) as first_failure:
            result = self._load_stepping(start, start_multipliers, where, first_failure)
        for c in comps:
            c.commit()
        result.time = time.perf_counter() - t0
        return result

    def _restore(self, positions, multipliers):
        self.scene.body.positions = positions
        for c, mult, active in multipliers:
            if mult is not None:
                c.multiplier, c.active = mult, active

    def _load_stepping(self, start, start_multipliers, where, first_failure):
        comps = self.scene.components
        history = list(getattr(first_failure, "residual_history", []))
        total = SolveResult(load_steps=0)
        done, step, halvings = 0.0, 0.5, 0
        self._restore(start, start_multipliers)
        while done < 1.0:
            target = min(1.0, done + step)
            for c in comps:
                c.set_load_fraction(target)
            saved = (self.scene.body.positions,
                     [(c, getattr(c, "multiplier", None), getattr(c, "active", None)) for c in comps])
            try:
                r = self.newton.minimize(where)
            except (SolverDivergedError, InvertedElementError) as exc:
                history += list(getattr(exc, "residual_history", []))
                self._restore(*saved)
                halvings += 1
                if halvings > self.max_load_halvings:
                    for c in comps:
                        c.set_load_fraction(done)
                    raise SolverDivergedError(
                        f"{where}no convergence even with load increments of {step:.3g} "
                        f"(reached {done:.1%} of the load): {exc}", history) from exc
                step *= 0.5
                continue
            total.iterations += r.iterations
            total.projected_iterations += r.projected_iterations
            total.residual_history += r.residual_history
            total.load_steps += 1
            total.energy, total.multipliers, total.converged = r.energy, r.multipliers, True
            done = target
            step = min(1.0, step * 1.5)
        return total
