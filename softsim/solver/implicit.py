"""Implicit (backward) Euler dynamics with Rayleigh damping (SOFA's ``EulerImplicitSolver``).

One time step of length h from positions xₙ and velocities vₙ solves

    M (vₙ₊₁ − vₙ)/h = f(xₙ₊₁) − (α M + β Kₙ) vₙ₊₁,     xₙ₊₁ = xₙ + h vₙ₊₁,

with the internal and external forces f = −∇(E_elastic + E_external), Rayleigh damping
coefficients α (``rayleigh_mass``, 1/s) and β (``rayleigh_stiffness``, s) and Kₙ the stiffness at the
start of the step. This is the stationarity condition of the incremental potential

    Φ(x) = E(x) + 1/(2h²) ‖x − x̃‖²_M + α/(2h) ‖x − xₙ‖²_M + β/(2h) (x − xₙ)ᵀ Kₙ (x − xₙ),
    x̃ = xₙ + h vₙ,

which :class:`~softsim.solver.newton.Newton` minimises with the scene's components (fixed boxes,
cables, gravity) plus two terms of its own (:mod:`softsim.terms`), handed to Newton like any
other: :class:`~softsim.terms.InertiaTerm`, the inertia/mass-damping term (diagonal Hessian
M (1/h² + α/h)) and the stiffness-damping term (Hessian β/h Kₙ, Kₙ the rest stiffness of every element turned
by its rotation at xₙ, as in SOFA's corotational force field: positive semi-definite, so damping
never feeds energy into a mode, whatever Hessian regularisation Newton uses). With ``newton_iterations=1`` and a step that starts at xₙ this is exactly
SOFA's linearised Euler step; more iterations solve the nonlinear step to ``tolerance``.
Velocities are vₙ₊₁ = (xₙ₊₁ − xₙ)/h, kept in :attr:`ImplicitEuler.velocities` (also set as
``scene.velocities``). Prescribed (Dirichlet) positions are applied to xₙ at the start of a step,
so a moved fixed region jumps to its new targets before the step and its vertices have zero
velocity within that step.
"""
import warnings

import numpy as np

from ..errors import SolverDivergedError
from ..terms.damping import RayleighDampingTerm
from ..terms.inertia import InertiaTerm
from .newton import Newton
from .options import SolveOptions
from .result import SolveResult
from .strategy import make_step_strategy


#: the linear solver of ``linear_solver="auto"``'s one-iteration steps without constraints or
#: contact (measured: ``benchmarks/bench_dynamics.py``)
FAST_LINEAR_SOLVER = "warp_pcg_fast"
ROUNDOFF_RESIDUAL = 1e-9  #: relative residual below which a failed line search still accepts the step
#: The accuracy (relative residual after the step) a one-iteration step must reach to count as
#: converged unless ``accuracy=`` says otherwise. Measured on a clamped beam (E = 0.1 and 1 MPa,
#: dt = 1 to 16 ms, 90 steps): the step's relative error against a converged implicit-Euler step
#: from the same state was 0.05 × this estimate (median; 0.03–0.66× from 5 % to 95 %,
#: log-log correlation 0.90), so 0.5 flags steps whose velocity may be several % off.
ONE_ITERATION_ACCURACY = 0.5


class InaccurateStepWarning(UserWarning):
    """Implicit steps missed the accuracy their integrator asks for (see ``accuracy``)."""


SCHEMES = ("euler", "bdf2")   #: the integration formulas of ImplicitEuler(scheme=...)
_BDF2_X, _BDF2_V = "bdf2.previous_positions", "bdf2.previous_velocities"   # its memory's names
_ADVICE = "Take a smaller dt or more newton_iterations, or set ImplicitEuler(accuracy=...)"


# The integrator's terms before the Term protocol (private names, kept for one release).
_InertiaTerm = InertiaTerm
_StiffnessDampingTerm = RayleighDampingTerm


class ImplicitEuler:
    """Backward-Euler time integrator with Rayleigh damping.

    Parameters
    ----------
    scene : Scene
        Body and components; gravity and loads act as in the static solve.
    dt : float
        Time step h in s.
    rayleigh_mass : float
        Mass-proportional damping α in 1/s (SOFA ``rayleighMass``).
    rayleigh_stiffness : float
        Stiffness-proportional damping β in s (SOFA ``rayleighStiffness``).
    newton_iterations : int
        Most Newton iterations per step (1 = SOFA's linearised step). The step is accepted after
        them even if it misses ``accuracy`` (``result.converged`` tells), unless
        ``require_convergence``.
    tolerance : float
        Relative residual at which a step's Newton loop stops early.
    accuracy : float or None
        The relative residual a step must end at to count as converged: every step reports
        ``result.accuracy``, the relative residual of the implicit-Euler equations after its
        iterations (the norm of the unbalanced force over the step's force scale, the largest of
        the elastic, external and inertial force norms), and ``result.converged`` is
        ``accuracy <= this``. Default (None): ``tolerance`` for a step of several Newton
        iterations, :data:`ONE_ITERATION_ACCURACY` (0.5) for a one-iteration step (its measured
        error is about 0.05 × its accuracy estimate, see there). Steps that miss it are counted
        (:attr:`missed_steps`) and warned about once (:class:`InaccurateStepWarning`): at the
        end of :meth:`run`, with their count; at the first miss of steps taken one by one.
    linear_solver : str
        ``"auto"`` (default): for a one-iteration step (``newton_iterations=1``, SOFA's
        linearised step) of a scene without constraints (cables, cavity volumes) or contact,
        ``"warp_pcg_fast"``, CG to a relative residual of 1e-3
        preconditioned by a stored single-precision factorisation turned by the node rotations,
        K applied matrix-free where the terms allow, warm-started from the last solutions: the
        exact one-iteration step to 0.02 % of the tip path of ``bench_dynamics.py`` at 2.5×
        its speed on 19k tets (6.1× on 100k), refactorised only when CG needs more than 8
        iterations (the ``"warp_pcg_fast"`` preset of
        :class:`~softsim.solver.strategy.PreconditionedCG`). Its memory (stored matrix, last
        solutions) is part of the integrator's :meth:`checkpoint`, so a run restored from it
        repeats the original bit for bit. Other steps (a Newton solve to ``tolerance``, a
        KKT system) use the exact direct solver (PARDISO, else SuperLU), chosen per step.
        ``"pardiso"`` (or ``"splu"``) takes exact steps with a fresh factorisation each; any
        other name of
        :func:`~softsim.solver.linear.make_linear_solver`. ``"stale"`` reuses the
        factorisation of an earlier iteration or step while its iterations contract (a
        stale-Hessian Newton, :mod:`softsim.solver.strategy.stale`); use it with several
        ``newton_iterations`` and a ``tolerance`` (e.g. 6 and 1e-3), since one iteration with
        a stale matrix is a cruder step than one exact iteration.
    scheme : {"euler", "bdf2"}
        ``"euler"`` (default): backward Euler, first order in dt. ``"bdf2"``: the second-order
        backward differentiation formula, xₙ₊₁ − 4/3 xₙ + 1/3 xₙ₋₁ = 2/3 h vₙ₊₁ (and alike for
        v), the same incremental potential with the step 2h/3 and the prediction
        x̃ = 4/3 xₙ − 1/3 xₙ₋₁ + 2h/3 (4/3 vₙ − 1/3 vₙ₋₁) (its first step is backward Euler; the
        last step's start is part of :meth:`memory`, so a restored run repeats the original).
        Less numerical damping than backward Euler: a released beam keeps its energy far longer.
    require_convergence : bool
        Raise :class:`~softsim.errors.SolverDivergedError` when a step misses ``accuracy``
        within ``newton_iterations``.

    Attributes
    ----------
    velocities : (n, 3) ndarray
        Vertex velocities in m/s (starts at zero), kept in the scene's state.
    time : float
        Simulated time in s, kept in the scene's state (:meth:`Scene.state`, :meth:`Scene.set_state`
        save and restore both).
    steps : int
        Steps taken.
    missed_steps : int
        Steps that missed ``accuracy`` (accepted unconverged); ``worst_accuracy`` the largest
        ``result.accuracy`` among all steps.
    """

    def __init__(self, scene, dt, rayleigh_mass=0.0, rayleigh_stiffness=0.0, newton_iterations=1,
                 tolerance=1e-6, linear_solver="auto", hessian="auto", require_convergence=False,
                 accuracy=None, scheme="euler"):
        if not dt > 0:
            raise ValueError(f"dt must be > 0 s, got {dt}")
        if rayleigh_mass < 0 or rayleigh_stiffness < 0:
            raise ValueError(f"Rayleigh coefficients must be >= 0, got mass {rayleigh_mass}, "
                             f"stiffness {rayleigh_stiffness}")
        if int(newton_iterations) < 1:
            raise ValueError(f"newton_iterations must be >= 1, got {newton_iterations}")
        if scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {', '.join(map(repr, SCHEMES))}, got {scheme!r}")
        if accuracy is not None and not (np.isfinite(accuracy) and accuracy >= 0):
            raise ValueError(f"accuracy must be a relative residual >= 0, got {accuracy!r}")
        self.scene = scene
        self.body = scene.body
        self.dt = float(dt)
        self.accuracy = None if accuracy is None else float(accuracy)
        self.scheme = scheme
        self._previous = None    # BDF2: (x, v) at the start of the last step
        self.missed_steps = 0
        self.worst_accuracy = 0.0
        self._warned = False     # the first miss of steps taken one by one was warned about
        self._in_run = False     # run() warns once at its end instead
        self.rayleigh_mass = float(rayleigh_mass)
        self.rayleigh_stiffness = float(rayleigh_stiffness)
        self.require_convergence = bool(require_convergence)
        self._inertia = InertiaTerm(self.body.masses)
        self._damping = scene.stiffness_damping_term()   # RayleighDampingTerm (one per body)
        self._auto = isinstance(linear_solver, str) and linear_solver == "auto"
        # Newton's own strategy: the exact direct one under "auto" (the steps the fast one does not
        # take, and a direct call of newton.minimize), else the one asked for
        self.newton = Newton(scene, tolerance=tolerance, max_iterations=int(newton_iterations),
                             linear_solver=linear_solver, hessian=hessian, terms=[self._inertia, self._damping])
        self._fast = make_step_strategy(FAST_LINEAR_SOLVER) if self._auto else None   # "auto": the fast step's
        # a step starts from its positions (see step): trial points on the same grid let it reuse
        # the last step's final evaluation
        self.newton.problem.round_to_positions = True
        self.velocities = np.zeros((self.body.n_vertices, 3))
        scene.velocities = self.velocities
        self.time = 0.0
        self.steps = 0

    @property
    def velocities(self) -> np.ndarray:
        """Vertex velocities, (n, 3) m/s: the scene's (``scene.velocities``, part of
        :meth:`Scene.state <softsim.scene.Scene.state>`; zero if the scene has none)."""
        v = self.scene.velocities
        return np.zeros((self.body.n_vertices, 3)) if v is None else v

    @velocities.setter
    def velocities(self, value):
        self.scene.velocities = value

    @property
    def time(self) -> float:
        """Simulated time, s: the scene's (``scene.time``, part of its state)."""
        return self.scene.time

    @time.setter
    def time(self, value):
        self.scene.time = float(value)

    def set_velocities(self, velocities):
        """Set the vertex velocities, (n, 3) m/s."""
        v = np.asarray(velocities, float).reshape(self.body.n_vertices, 3)
        if not np.all(np.isfinite(v)):
            raise ValueError("velocities must be finite")
        self.velocities = v.copy()
        self.scene.velocities = self.velocities

    @property
    def strategy(self):
        """The step strategy of every step (None: ``linear_solver="auto"``'s choice per step);
        setting it (a strategy, a registry name or a linear solver) ends the ``"auto"`` choice."""
        return None if self._auto else self.newton.strategy

    @strategy.setter
    def strategy(self, value):
        self._auto = False
        self.newton.strategy = make_step_strategy(value)

    def step(self, options=None) -> SolveResult:
        """Advance one time step; returns the step's :class:`SolveResult`.

        Parameters
        ----------
        options : SolveOptions, dict or None
            This step's Newton options (:class:`~softsim.solver.options.SolveOptions`:
            ``max_iterations``, ``tolerance``, ``hessian``, ``strategy``, ...); the integrator's
            settings where left None (under ``linear_solver="auto"`` the strategy is chosen per
            step, see :meth:`step_strategy`).
        """
        options = SolveOptions.of(options)
        options = options.merged(max_iterations=self.newton.max_iterations, tolerance=self.newton.tolerance)
        options = options.merged(strategy=self.step_strategy(options.max_iterations))
        # Prescribed (Dirichlet) positions take effect at the start of the step, so the
        # damping matrix is captured at the configuration Newton starts from.
        # Set as positions, as a state restored from SimState (positions) is: a step then starts
        # from the same bits whether the run went on or was restored, so a restored run repeats
        # the original bit for bit. The line search's trial points lie on the same grid
        # (Problem.round_to_positions), so the last step's final evaluation is reused.
        x_n = self.body.positions
        for part in self.scene.fixed_regions():
            part.apply_to(x_n)
        self.body.positions = x_n
        where = f"implicit Euler step {self.steps + 1} (t = {self.time + self.dt:.6g} s): "
        v_n = self.velocities
        if self.scheme == "bdf2" and self._previous is not None:
            x_prev, v_prev = self._previous
            h, x_start = 2.0 * self.dt / 3.0, (4.0 * x_n - x_prev) / 3.0
            self._inertia.set_step(x_start, (4.0 * v_n - v_prev) / 3.0, h, self.rayleigh_mass)
            self._damping.set_step(x_start, self.rayleigh_stiffness / h)
        else:
            h, x_start = self.dt, x_n
            self._inertia.set_step(x_n, v_n, self.dt, self.rayleigh_mass)
            self._damping.set_step(x_n, self.rayleigh_stiffness / self.dt)
        try:
            result = self.newton.minimize(where, options)
        except SolverDivergedError as exc:
            history = list(exc.residual_history)
            out_of_iterations = len(history) == options.max_iterations + 1
            # A residual at round-off level cannot be reduced further, so the line search may fail
            # there (e.g. a body at rest with tolerance 0): the step is as converged as it gets.
            at_roundoff = bool(history) and history[-1] <= ROUNDOFF_RESIDUAL
            required = self.required_accuracy(options)
            missed = not (bool(history) and history[-1] <= required)
            if not at_roundoff and ((self.require_convergence and missed) or not out_of_iterations):
                raise
            done = getattr(exc, "result", None)
            result = SolveResult(converged=bool(history) and history[-1] <= options.tolerance,
                                 iterations=len(history) - 1, residual_history=history,
                                 factorizations=getattr(done, "factorizations", 0),
                                 reused_factorizations=getattr(done, "reused_factorizations", 0),
                                 projected_iterations=getattr(done, "projected_iterations", 0))
            # Newton's objective at its last point is the incremental potential there (no second
            # evaluation of the energies)
            energy = getattr(done, "energy", None)
            result.energy = float(energy) if energy is not None and np.isfinite(energy) else \
                self._incremental_potential()
        x = self.body.positions
        if not np.all(np.isfinite(x)):
            raise SolverDivergedError(f"{where}non-finite positions", result.residual_history)
        self._judge(result, options, where)
        if self.scheme == "bdf2":
            self._previous = (x_n.copy(), np.array(v_n, float, copy=True))
        self.velocities = (x - x_start) / h
        self.scene.velocities = self.velocities
        self.scene.commit()
        self.time += self.dt
        self.steps += 1
        return result

    def required_accuracy(self, options=None) -> float:
        """The relative residual a step (with ``options``, a :class:`SolveOptions`) must end at
        to count as converged: ``accuracy``, else ``tolerance`` for a step of several Newton
        iterations and :data:`ONE_ITERATION_ACCURACY` for a one-iteration one."""
        if self.accuracy is not None:
            return self.accuracy
        options = SolveOptions.of(options)
        iterations = self.newton.max_iterations if options.max_iterations is None else int(options.max_iterations)
        tolerance = self.newton.tolerance if options.tolerance is None else float(options.tolerance)
        return tolerance if iterations > 1 else ONE_ITERATION_ACCURACY

    def _judge(self, result, options, where):
        """Set the step's ``accuracy`` and ``converged`` (met the required accuracy); count a
        miss and warn about the first of steps taken one by one."""
        required = self.required_accuracy(options)
        result.accuracy = float(result.residual)
        newton_met = result.converged and required >= options.tolerance   # Newton stopped at it (or round-off)
        result.converged = bool(newton_met or result.accuracy <= required or result.accuracy <= ROUNDOFF_RESIDUAL)
        self.worst_accuracy = max(self.worst_accuracy, result.accuracy)
        if result.converged:
            return
        self.missed_steps += 1
        if not self._in_run and not self._warned:
            self._warned = True
            warnings.warn(f"{where}the step missed the accuracy {required:.3g} (relative residual "
                          f"{result.accuracy:.3g}); further misses are counted in missed_steps. "
                          f"{_ADVICE}", InaccurateStepWarning, stacklevel=3)

    def step_strategy(self, max_iterations=None):
        """The step strategy of the next step (with at most ``max_iterations`` Newton iterations,
        default the integrator's). ``linear_solver="auto"``: the fast step (``FAST_LINEAR_SOLVER``)
        for a one-iteration step of a scene without constraints (cables, cavity volumes) and
        contact, the exact direct strategy otherwise (a Newton solve to a tolerance, or a KKT
        system, needs exact linear solves: with CG to 1e-3 its line search stalls near 1e-4).
        Chosen per step from the scene's components, so a restored run chooses alike. Otherwise
        the one strategy of every step (:attr:`strategy`)."""
        if not self._auto:
            return self.newton.strategy
        max_iterations = self.newton.max_iterations if max_iterations is None else int(max_iterations)
        terms, constraints, _ = self.newton.problem.components()
        if max_iterations == 1 and not constraints and not any(t.dynamic for t in terms):
            return self._fast
        return self.newton.strategy

    @property
    def _remembering(self):
        """The strategy whose memory is the integrator's: under ``"auto"`` the fast step's (kept
        across the exact steps between), else the one in use."""
        return self._fast if self._auto else self.newton.strategy

    # ------------------------------------------------------------------ checkpoints
    def memory(self):
        """What the step strategy remembers between steps (its stored preconditioner's matrix,
        the last solutions its CG starts from), read-only arrays by name; {} for the direct
        strategies."""
        from ..state import frozen_memory
        memory = dict(self._remembering.memory())
        if self._previous is not None:
            memory[_BDF2_X], memory[_BDF2_V] = self._previous
        return frozen_memory(memory)

    def set_memory(self, memory):
        """Continue from a :meth:`memory` (an empty one, or another strategy's: start afresh)."""
        memory = dict(memory)
        x, v = memory.pop(_BDF2_X, None), memory.pop(_BDF2_V, None)
        self._previous = None if x is None or self.scheme != "bdf2" else (np.array(x, float), np.array(v, float))
        self._remembering.set_memory(memory)

    def checkpoint(self):
        """The scene's state, the step strategy's memory and the step count, as an
        :class:`~softsim.solver.checkpoint.IntegratorCheckpoint`: :meth:`restore` continues from
        it bit for bit (also in a new integrator on a scene built alike)."""
        from .checkpoint import IntegratorCheckpoint
        return IntegratorCheckpoint(self.scene.state(), self.memory(), self.steps)

    def restore(self, checkpoint):
        """Put back a :meth:`checkpoint` (the scene's state, the strategy's memory, the steps)."""
        from .checkpoint import IntegratorCheckpoint
        if not isinstance(checkpoint, IntegratorCheckpoint):
            raise TypeError(f"expected an IntegratorCheckpoint, got {type(checkpoint).__name__}")
        self.scene.set_state(checkpoint.state)
        self.set_memory(checkpoint.memory)
        self.steps = checkpoint.steps

    def run(self, n_steps, callback=None):
        """Take ``n_steps`` steps; ``callback(integrator, result)`` after each. Returns the results."""
        results = []
        self._in_run = True
        try:
            for _ in range(int(n_steps)):
                r = self.step()
                results.append(r)
                if callback is not None:
                    callback(self, r)
        finally:
            self._in_run = False
            missed = [r for r in results if not r.converged]
            if missed:
                warnings.warn(f"{len(missed)} of {len(results)} implicit Euler steps missed the accuracy "
                              f"{self.required_accuracy():.3g} (worst relative residual "
                              f"{max(r.accuracy for r in missed):.3g}). {_ADVICE}", InaccurateStepWarning,
                              stacklevel=2)
        return results

    def _incremental_potential(self):
        """Φ at the current positions: what a step's Newton loop minimises, J."""
        x = self.body.positions
        return self.potential_energy() + self._inertia.energy(x) + self._damping.energy(x)

    # ------------------------------------------------------------------ diagnostics
    def kinetic_energy(self) -> float:
        """½ Σ m v², J."""
        return 0.5 * float(np.sum(self.body.masses[:, None] * self.velocities ** 2))

    def potential_energy(self) -> float:
        """Elastic energy plus the energies of every energy term of the scene (gravity, point
        loads, force-controlled cables: :meth:`Scene.energy_terms`), J."""
        return self.scene.potential_energy()

    def total_energy(self) -> float:
        """Kinetic plus potential energy, J."""
        return self.kinetic_energy() + self.potential_energy()
