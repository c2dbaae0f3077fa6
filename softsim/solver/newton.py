"""Newton's method on the total potential energy, with exact Lagrange-multiplier constraints.

Newton is a short loop over three parts, each in its own module:

- a :class:`~softsim.solver.problem.Problem` — the scene's terms (:mod:`softsim.terms`) and
  constraints over the free dofs: objective, gradient, KKT residual, assembled matrix, step;
- a step strategy (:mod:`softsim.solver.strategy`) — which factorisation each KKT step solves
  with (a fresh regularised one, a stored one, CG preconditioned by a stored one) and what
  happens after a step and after a failed one;
- a :class:`~softsim.solver.regularization.Regularization` — how a fresh matrix is made
  factorisable (exact / projected / shifted);
- a :class:`~softsim.solver.line_search.BacktrackingLineSearch` on the l1 merit function.

Unknowns are the free vertex positions x (Dirichlet vertices are held at their targets) and
the multipliers T of the active constraints; x is iterated as displacements u = x − X from the
rest positions X, which keeps their full precision (see :attr:`SoftBody.displacements`). Each
iteration solves the KKT system

    [ K   Jᵀ ] [dx]     [ g + Jᵀ T ]        K = Σ_t ∇²E_t + Σ T_i ∇²c_i
    [ J   0  ] [dT] = − [ c         ]

by the Schur complement with one factorisation of K: Y = K⁻¹Jᵀ, (J Y) T = J u + c,
dx = u − Y T with u = −K⁻¹ g (the new multipliers directly). Unilateral constraints (cables:
c ≤ 0, T ≥ 0) use an active set. Steps are globalised with a backtracking line search on the l1
merit function E + Σ ν|c| (the energy when no constraint is active), a trial point that fails it
moved back onto the constraints by the step's second-order correction first (the Maratos
effect, :meth:`Problem.second_order_correction
<softsim.solver.problem.Problem.second_order_correction>`); with ``watchdog_steps``
a first full step that fails Armijo's condition is taken anyway and the merit must fall below
where it began within that many steps, else Newton goes back there and backtracks (the
watchdog technique, see :class:`Newton`).
"""
import time

import numpy as np

from ..errors import IndefiniteMatrixError, InvertedElementError, SolverDivergedError
from .line_search import BacktrackingLineSearch, Trial
from .options import SolveOptions
from .problem import Problem, roundoff_force  # noqa: F401  (roundoff_force: public here since the first release)
from .regularization import Regularization
from .result import SolveResult
from .strategy import StepContext, make_step_strategy


class Newton:
    """One Newton minimisation of a scene's potential energy at its current loads.

    Parameters
    ----------
    scene : Scene
        Body and components.
    tolerance : float
        Relative residual ‖free residual‖ / force scale at which to stop (and |c| / scale for
        constraints). The force scale is the largest of the elastic force norm, the external
        force norm, the constraint force norm and 1e-6 E L² (E the stiffest Young's modulus, L
        the bounding-box diagonal). Any tolerance is reachable: a residual at the round-off floor
        of the elastic forces, ‖r‖ ≤ :func:`roundoff_force` (about 1e-10 of 1e-6 E L² on coarse
        meshes, less on fine ones), also counts as converged. In float64 the relative residual
        itself reaches 1e-11 to 1e-12 on small loads (measured on SoftRobots' finger), so
        tolerances down to 1e-10 are met by the relative test alone.
    max_iterations : int
    linear_solver : str, linear solver or step strategy
        The step strategy (:func:`~softsim.solver.strategy.make_step_strategy`): a registry name
        (``"auto"``, ``"pardiso"``, ``"splu"``, ``"stale"``, ``"warp_pcg"``, ...), a linear solver
        object (used by the direct strategy) or a :class:`~softsim.solver.strategy.StepStrategy`.
    hessian : {"auto", "exact", "projected", "shift"}
        The :class:`~softsim.solver.regularization.Regularization` mode: ``auto`` uses the exact
        Hessian and, only when it is indefinite, projects every element block to SPD for that
        iteration; ``shift`` adds τ·diag(K) instead (τ = 1e-3, ×10 until the Cholesky
        factorisation succeeds); ``projected`` always projects; ``exact`` never does
        (Bunch–Kaufman solve of the indefinite system).
    max_backtracks : int
        Line-search trial points per iteration.
    terms : sequence of :class:`~softsim.terms.Term`
        Terms added to the scene's (a time integrator's inertia and damping).
    regularize_first_iteration : bool
        Regularise at once in the first iteration (see
        :class:`~softsim.solver.regularization.Regularization`).
    watchdog_steps : int
        The watchdog (non-monotone) line search: when the first iteration's full step (along a
        descent direction) fails Armijo's condition, it is taken anyway (a *relaxed* step: the
        trial point only has to be valid with a finite energy), and so are the next ones, up to
        ``watchdog_steps`` in all; if by then the merit has not fallen by Armijo's decrease
        below the point where the relaxed steps began, Newton goes back there and takes the
        backtracking line search it skipped (Chamberlain, Powell, Lemaréchal & Pedersen 1982:
        globally convergent like the monotone search). 0: the monotone search only. An equilibrium reached by relaxed steps
        is kept only if its merit is no higher than at their start. Full steps matter where
        geometric nonlinearity makes the first Newton step stretch a bending body (a cantilever
        at 8 g, 22k tets: 6 iterations as full-step Newton, not 11 with backtracking; see
        ``benchmarks/bench_newton.py``). Relaxed steps begin only with the first iteration (from
        the equilibrium of the previous load, as a rule). They are taken only away from the
        solution (relative residual ≥ 1e-4) and never with a stored (stale) factorisation. On
        the inchworm's cable and contact solves relaxed steps cost iterations instead of saving
        them (see :class:`~softsim.solver.static.StaticSolver`): off by default.
    """

    def __init__(self, scene, tolerance=1e-8, max_iterations=30, linear_solver="auto", hessian="auto",
                 max_backtracks=20, terms=(), regularize_first_iteration=False, watchdog_steps=0):
        self.regularization = Regularization(hessian, regularize_first_iteration)
        self.scene = scene
        self.body = scene.body
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.line_search = BacktrackingLineSearch(max_backtracks)
        if int(watchdog_steps) < 0:
            raise ValueError(f"watchdog_steps must be >= 0, got {watchdog_steps}")
        self.watchdog_steps = int(watchdog_steps)
        self.strategy = make_step_strategy(linear_solver)
        self.problem = Problem(scene, terms)

    # ------------------------------------------------------------------ options
    @property
    def linear(self):
        """The strategy's linear solver (setting it sets :attr:`strategy`:
        :func:`~softsim.solver.strategy.make_step_strategy` of the value)."""
        return self.strategy.linear

    @linear.setter
    def linear(self, solver):
        self.strategy = make_step_strategy(solver)

    @property
    def hessian_mode(self) -> str:
        return self.regularization.mode

    @property
    def regularize_first_iteration(self) -> bool:
        """Skip the exact factorisation in the first iteration (the regularisation's setting)."""
        return self.regularization.regularize_first_iteration

    @regularize_first_iteration.setter
    def regularize_first_iteration(self, value):
        self.regularization.regularize_first_iteration = bool(value)

    @property
    def max_backtracks(self) -> int:
        return self.line_search.max_backtracks

    @max_backtracks.setter
    def max_backtracks(self, value):
        self.line_search.max_backtracks = int(value)

    @property
    def extra_terms(self) -> list:
        """The terms added to the scene's (the problem's ``extra_terms``)."""
        return self.problem.extra_terms

    @extra_terms.setter
    def extra_terms(self, terms):
        self.problem.extra_terms = list(terms)

    # ------------------------------------------------------------------ diagnostics
    def _components(self):
        """(terms, constraints, fixed regions) in effect now."""
        return self.problem.components()

    def _energy_gradient(self, x, terms=None):
        """Objective, gradient, internal and external force norms at positions x, as the
        solver evaluates them (``terms``: those of :meth:`_components`, default)."""
        terms = self._components()[0] if terms is None else terms
        return self.problem.evaluate(np.asarray(x, float) - self.body.rest_positions, terms)[:4]

    def _add_blocks(self, *args, **kwargs):
        """Removed: the terms' Hessians are assembled by :meth:`Problem.assemble
        <softsim.solver.problem.Problem.assemble>` (kept only so that timing hooks that wrap this
        name keep working)."""
        raise NotImplementedError("Newton._add_blocks was replaced by Newton.problem.assemble")

    # ------------------------------------------------------------------ one iteration
    def _iterate(self, fact, u, x, T, energy, g, vals, jacs, active, rel, cviol, it, where, history,
                 relaxed=False):
        """The KKT step with ``fact`` and its line search (``relaxed``: the watchdog's relaxed
        step): (accepted trial point, new active set, the full step dx, dT, the new multipliers)."""
        p = self.problem
        dx, T_new, active = p.kkt_step(fact, g, vals, jacs, active)
        dT = T_new - T
        if not (np.all(np.isfinite(dx)) and np.all(np.isfinite(dT))):
            raise SolverDivergedError(f"{where}linear solve produced non-finite values at Newton iteration "
                                      f"{it}", history)
        return self.line_search.search(p, u, x, T, dT, dx, T_new, energy, g, vals, active, rel, cviol, it,
                                       where, history, relaxed), active, dx, dT, T_new

    # ------------------------------------------------------------------ solve
    def minimize(self, where: str = "", options=None) -> SolveResult:
        """Minimise at the current loads from the current positions.

        Parameters
        ----------
        where : str
            Prefix of error messages.
        options : SolveOptions, dict or None
            This solve's ``max_iterations``, ``tolerance``, ``hessian``,
            ``regularize_first_iteration``, ``strategy`` and ``watchdog_steps`` where set (:class:`SolveOptions
            <softsim.solver.options.SolveOptions>`); the solver's own settings otherwise.
        """
        t0 = time.perf_counter()
        options = SolveOptions.of(options)
        max_iterations = self.max_iterations if options.max_iterations is None else int(options.max_iterations)
        tolerance = self.tolerance if options.tolerance is None else float(options.tolerance)
        strategy = self.strategy if options.strategy is None else make_step_strategy(options.strategy)
        p = self.problem
        u, T, active = p.begin(where)
        result = SolveResult()
        history = result.residual_history
        step = StepContext(p, self.regularization.with_options(options.hessian, options.regularize_first_iteration),
                           result, where)
        strategy.begin_solve(p)
        try:
            energy, g, f_int, f_ext, x = p.evaluate(u)
            if not np.isfinite(energy):
                raise InvertedElementError(f"{where}energy is not finite at the start of the solve")
            p.check_valid(x)  # e.g. prescribed targets that invert a corotational element
            vals, jacs = p.constraint_state(x)
            p.activate_violated(vals, active)  # a slack cable pulled too far becomes taut
            r, rel, cviol = p.residual(g, vals, jacs, T, active, f_int, f_ext)
            history.append(max(rel, cviol))
            ctol = max(tolerance, 64 * np.finfo(float).eps)
            previous_step = None   # ‖dx‖ of the previous iteration of this solve
            watch = None           # the watchdog's checkpoint while relaxed steps are out
            watchdog_steps = self.watchdog_steps if options.watchdog_steps is None else int(options.watchdog_steps)
            relax = watchdog_steps > 0
            search = self.line_search
            for it in range(max_iterations + 1):
                converged = rel <= max(tolerance, p.roundoff_rel) and cviol <= ctol
                back = False
                if watch is not None:
                    merit = search.merit(energy, vals, watch.weights)
                    if merit <= watch.merit + 1e-4 * watch.slope:
                        watch = None   # the relaxed steps paid off: Armijo's decrease from the checkpoint
                    elif converged:   # an equilibrium no higher than the checkpoint is kept
                        back = merit > watch.merit + 1e-10 * abs(watch.merit)
                        watch = None if not back else watch
                    elif watch.steps >= watchdog_steps:
                        back = True
                if back:
                    converged = False
                if converged:
                    result.converged = True
                    break
                if it == max_iterations:
                    break
                reused = False
                if back:   # to the checkpoint, and along its step with the line search it skipped
                    u, x, T, energy, g = watch.point.u, watch.point.x, watch.point.T, watch.point.energy, watch.point.g
                    vals, jacs, rel, cviol = watch.point.vals, watch.point.jacs, watch.point.rel, watch.point.cviol
                    p.restore(u)
                    active_new, dx = watch.active_new.copy(), watch.dx
                    s = search.search(p, u, x, T, watch.dT, dx, watch.T_new, energy, g, vals, active_new, rel,
                                      cviol, it, where, history)
                    result.watchdog_returns += 1
                    watch, previous_step = None, None
                else:
                    fact, reused = strategy.factorization(step, x, T, active, it)
                    relaxed = (relax or watch is not None) and not reused and max(rel, cviol) >= 1e-4
                    try:
                        s, active_new, dx, dT, T_new = self._iterate(fact, u, x, T, energy, g, vals, jacs, active,
                                                                     rel, cviol, it, where, history, relaxed)
                    except (IndefiniteMatrixError, SolverDivergedError) as error:
                        fact = strategy.recover(step, x, T, active, it, error, reused)
                        reused = False
                        relaxed = (relax or watch is not None) and max(rel, cviol) >= 1e-4
                        s, active_new, dx, dT, T_new = self._iterate(fact, u, x, T, energy, g, vals, jacs, active,
                                                                     rel, cviol, it, where, history, relaxed)
                    if watch is None and not s.sufficient:
                        weights = search.weights(T_new, active_new)
                        slope = search.slope(g, dx, vals, weights)
                        if slope < 0:   # a relaxed step along a descent direction: keep where it began
                            point = Trial(u, x, T, energy, g, f_int, f_ext, vals, jacs, r, rel, cviol)
                            watch = _Checkpoint(point, active_new.copy(), dx, dT, T_new, weights,
                                                search.merit(energy, vals, weights), slope)
                    if watch is not None:
                        watch.steps += 1
                        result.relaxed_steps += 1
                    relax = False   # relaxed steps start only with the first iteration's step
                if reused:
                    result.reused_factorizations += 1
                step_norm = float(np.linalg.norm(dx))
                strategy.accepted(step_norm, previous_step,
                                  s.rel <= max(tolerance, p.roundoff_rel) and s.cviol <= ctol, reused)
                previous_step = step_norm
                active = active_new
                u, x, T, energy, g = s.u, s.x, s.T, s.energy, s.g
                vals, jacs, r, rel, cviol = s.vals, s.jacs, s.r, s.rel, s.cviol
                f_int, f_ext = s.f_int, s.f_ext
                if p.activate_violated(vals, active):  # slack constraints that became violated
                    r, rel, cviol = p.residual(g, vals, jacs, T, active, s.f_int, s.f_ext)
                result.iterations += 1
                history.append(max(rel, cviol))
            p.end(u, T, active)
        finally:
            p.end_solve()
        result.energy = float(energy)
        result.time = time.perf_counter() - t0
        for i, c in enumerate(p.constraints):
            result.multipliers[c.name or f"constraint{i}"] = c.multiplier
        if not result.converged:
            error = SolverDivergedError(
                f"{where}Newton did not converge in {max_iterations} iterations "
                f"(relative residual {history[-1]:.3e}, tolerance {tolerance:.1e})", history)
            error.result = result   # what the solve did (a time step may accept it unconverged)
            raise error
        return result


class _Checkpoint:
    """Where the watchdog's relaxed steps began: the point (a :class:`Trial`), the step taken
    from it (its active set, dx, dT, new multipliers) and its merit's weights, value and slope;
    ``steps`` counts the relaxed steps since."""

    __slots__ = ("point", "active_new", "dx", "dT", "T_new", "weights", "merit", "slope", "steps")

    def __init__(self, point, active_new, dx, dT, T_new, weights, merit, slope):
        self.point, self.active_new = point, active_new
        self.dx, self.dT, self.T_new = dx, dT, T_new
        self.weights, self.merit, self.slope = weights, merit, slope
        self.steps = 0
