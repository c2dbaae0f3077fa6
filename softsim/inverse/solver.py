"""Inverse actuation of a quasi-static FEM model (SoftRobots.Inverse's QPInverseProblemSolver, by
sequential quadratic programming on the nonlinear model).

The unknowns are the actuators' forces f (cable tensions N, cavity pressures Pa; the actuators are
driven in their force mode), scaled per actuator to z = f / s. Each iteration, at the current
equilibrium x(f):

1. the sensitivities S = ∂(effector points)/∂f and D = ∂(strokes)/∂f by the implicit function
   theorem (:func:`~softsim.sensitivity.equilibrium_sensitivity`, the last Newton factorisation
   reused) — SoftRobots' W_ea and W_aa blocks of the constraint-space compliance;
2. the QP in the step Δz:
   minimise ½ |W^½ (e + S Δz)|² + ½ ε |Δz|²  subject to
   f_lo ≤ f + s Δz ≤ f_hi, s_lo ≤ stroke + D Δz ≤ s_hi, |Δz| ≤ ρ (a trust region),
   with e the goals' residuals D_g (p − target) (:mod:`.qp`, qpsolvers);
3. the forces f + s Δz applied and the **nonlinear** equilibrium solved (Newton, warm-started);
   the step is kept if the goals' objective fell (ρ grows), else halved (ρ shrinks) and retried.

It stops when every goal is met on the FEM model (|residual| ≤ ``tolerance``), or at the
constrained optimum (the QP's step is below ``step_tolerance`` of the actuators' scale: the
linearised problem has nothing left to gain inside the bounds), or after ``max_iterations``.
Force bounds hold exactly at every iterate (they are the QP's box); stroke bounds hold on the
linearisation and are checked on the FEM model after each solve (``stroke_violation``).
"""
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ActuationError, InvertedElementError, SolverDivergedError
from ..sensitivity import ActuatorInput, ActuatorOutput, PointsOutput, equilibrium_sensitivity, keep_last_factorization
from .goals import ActuatorBounds, PositionGoal
from .qp import DEFAULT_BACKEND, solve_qp


@dataclass
class InverseStep:
    """One accepted iteration: the forces after it, the objective, the largest goal error (m), the
    QP's KKT residual, the largest bound violations, the trust radius, timings (s)."""

    forces: np.ndarray
    objective: float
    max_error: float
    kkt: float
    force_violation: float
    stroke_violation: float
    radius: float
    time: dict


@dataclass
class InverseResult:
    """The outcome of :meth:`InverseSolver.solve`: ``status`` ``"reached"`` (every goal within
    tolerance), ``"optimum"`` (the constrained optimum: the goal is out of reach) or
    ``"max_iterations"``; the final forces and strokes, errors per goal (m), the steps."""

    status: str
    forces: np.ndarray
    strokes: np.ndarray
    errors: np.ndarray
    objective: float
    iterations: int
    steps: list = field(default_factory=list)
    time: float = 0.0

    @property
    def max_error(self) -> float:
        return float(self.errors.max(initial=0.0))


class InverseSolver:
    """Find actuator forces that bring effector points to their goals (see the module docstring).

    Parameters
    ----------
    scene : Scene
    goals : sequence of PositionGoal
    actuators : sequence of ActuatorBounds or actuators (default bounds)
    backend : str
        The :mod:`qpsolvers` backend (default ``"daqp"``).
    tolerance : float
        Goal error (m) at which a goal is met on the FEM model (default 1e-5 m).
    regularization : float
        ε relative to the largest diagonal entry of Sᵀ W S (keeps the QP strictly convex).
    radius : float
        The initial trust radius of the scaled step (1 = one actuator scale).
    scales : sequence of float, optional
        The force scale of each actuator (default: the width of its finite force range, else 1 N
        for a cable and 1 kPa for a cavity).
    step_tolerance : float
        A scaled QP step below this is the constrained optimum.
    max_solver_failures : int
        Rejected trials (no decrease, or a forward solve that failed) per iteration.
    sensitivity_tolerance : float
        Relative residual of the sensitivities' refined solves (the QP's model needs no more than
        1e-8; the goal is checked on the FEM model).
    """

    def __init__(self, scene, goals, actuators, backend=DEFAULT_BACKEND, tolerance=1e-5, regularization=1e-9,
                 radius=0.25, scales=None, step_tolerance=1e-9, max_solver_failures=6, sensitivity_tolerance=1e-8):
        self.scene = scene
        self.goals = list(goals)
        for g in self.goals:
            if not isinstance(g, PositionGoal):
                raise TypeError(f"inverse goals must be PositionGoal, got {type(g).__name__}")
        if not self.goals:
            raise ValueError("the inverse solver needs at least one goal")
        self.bounds = [a if isinstance(a, ActuatorBounds) else ActuatorBounds(a) for a in actuators]
        if not self.bounds:
            raise ValueError("the inverse solver needs at least one actuator")
        self.actuators = [b.actuator for b in self.bounds]
        self.backend, self.tolerance = backend, float(tolerance)
        self.regularization, self.radius0 = float(regularization), float(radius)
        self.step_tolerance, self.max_solver_failures = float(step_tolerance), int(max_solver_failures)
        self.sensitivity_tolerance = float(sensitivity_tolerance)
        self.lo = np.array([b.force[0] for b in self.bounds])
        self.hi = np.array([b.force[1] for b in self.bounds])
        if scales is None:
            width = self.hi - self.lo
            default = np.array([1.0 if a.unilateral else 1e3 for a in self.actuators])
            scales = np.where(np.isfinite(width) & (width > 0), width, default)
        self.scales = np.asarray(scales, float)
        keep_last_factorization(scene)
        self._points = []
        for g in self.goals:
            if not any(g.points is p for p in self._points):
                self._points.append(g.points)

    # ------------------------------------------------------------------ pieces
    def forces(self) -> np.ndarray:
        return np.array([a.force for a in self.actuators])

    def strokes(self) -> np.ndarray:
        return np.array([a.stroke for a in self.actuators])

    def residuals(self, x=None):
        """The stacked weighted goal residuals √w D (p − target) and each goal's error (m)."""
        x = self.scene.body.positions if x is None else x
        r = np.concatenate([np.sqrt(g.weight) * g.error(x) for g in self.goals])
        return r, np.array([g.distance(x) for g in self.goals])

    def apply(self, forces, where="inverse: "):
        """Drive every actuator at ``forces`` and solve the nonlinear equilibrium."""
        for a, f in zip(self.actuators, forces):
            a.set_force(float(f))
        return self.scene.solve_static(where)

    def sensitivity(self, inputs, outputs):
        """The equilibrium's sensitivity (:func:`~softsim.sensitivity.equilibrium_sensitivity`)."""
        return equilibrium_sensitivity(self.scene, inputs, outputs, tolerance=self.sensitivity_tolerance)

    def linearization(self):
        """(S_goals (rows of the residuals) per unit z, D_strokes per unit z, the sensitivity)."""
        outputs = [PointsOutput(p) for p in self._points] + [ActuatorOutput(a, "stroke") for a in self.actuators]
        S = self.sensitivity([ActuatorInput(a, "force") for a in self.actuators], outputs)
        rows = []
        for g in self.goals:
            k = next(i for i, p in enumerate(self._points) if p is g.points)
            block = S.block(k)[3 * g.index:3 * g.index + 3]
            rows.append(np.sqrt(g.weight) * (g.directions @ block))
        A = np.vstack(rows) * self.scales[None, :]
        D = S.jacobian[-len(self.actuators):] * self.scales[None, :]
        return A, D, S

    def qp_step(self, r, A, D, radius):
        """The QP of the module docstring at residual r; returns the QP solution (scaled step)."""
        n = len(self.actuators)
        P = A.T @ A
        unit = max(float(np.max(np.diag(P))), 1e-300)
        # the QP normalised to a unit Hessian (the backends' tolerances are absolute: an objective
        # of (0.01 mm)² in SI units would be "solved" by any point)
        P = P / unit + self.regularization * np.eye(n)
        q = A.T @ r / unit
        f, s = self.forces(), self.strokes()
        self._unit = unit
        lb = np.maximum((self.lo - f) / self.scales, -radius)
        ub = np.minimum((self.hi - f) / self.scales, radius)
        lb, ub = np.minimum(lb, 0.0), np.maximum(ub, 0.0)   # 0 stays feasible (f may sit on a bound)
        G, h = [], []
        for i, b in enumerate(self.bounds):
            if np.isfinite(b.stroke[1]):
                G.append(D[i]), h.append(b.stroke[1] - s[i])
            if np.isfinite(b.stroke[0]):
                G.append(-D[i]), h.append(s[i] - b.stroke[0])
        G = np.array(G).reshape(-1, n)
        h = np.array(h)
        return solve_qp(P, q, G, h, lb, ub, self.backend), (P, q, G, h, lb, ub)

    def violations(self):
        f, s = self.forces(), self.strokes()
        fv = float(np.max(np.concatenate([self.lo - f, f - self.hi, [0.0]])))
        sl = np.array([b.stroke[0] for b in self.bounds])
        sh = np.array([b.stroke[1] for b in self.bounds])
        sv = float(np.max(np.concatenate([(sl - s)[np.isfinite(sl)], (s - sh)[np.isfinite(sh)], [0.0]])))
        return fv, sv

    # ------------------------------------------------------------------ the iteration
    def solve(self, max_iterations=30, callback=None) -> InverseResult:
        """Iterate from the current state (every actuator switched to its force mode at its current
        force, the equilibrium re-solved) until the goals are met or the constrained optimum."""
        t_start = time.perf_counter()
        f = np.clip(self.forces(), self.lo, self.hi)
        self.apply(f)
        r, errors = self.residuals()
        objective = 0.5 * float(r @ r)
        radius = self.radius0
        steps, status = [], "max_iterations"
        for it in range(max_iterations):
            if errors.max() <= self.tolerance:
                status = "reached"
                break
            t0 = time.perf_counter()
            A, D, S = self.linearization()
            t_sens = time.perf_counter() - t0
            state = self.scene.state()
            accepted, failures, t_qp, t_fwd = False, 0, 0.0, 0.0
            while not accepted:
                qp, (P, q, *_) = self.qp_step(r, A, D, radius)
                t_qp += qp.time
                dz = qp.z
                # the linearised objective's decrease (P, q are normalised by unit = max diag AᵀA)
                predicted = -(q @ dz + 0.5 * dz @ P @ dz) * self._unit
                if np.abs(dz).max() <= self.step_tolerance or predicted <= 1e-10 * objective:
                    break
                f_new = np.clip(f + self.scales * dz, self.lo, self.hi)
                t1 = time.perf_counter()
                try:
                    self.apply(f_new)
                    r_new, errors_new = self.residuals()
                    obj_new = 0.5 * float(r_new @ r_new)
                except (SolverDivergedError, InvertedElementError, ActuationError):   # a failed trial
                    obj_new = np.inf
                t_fwd += time.perf_counter() - t1
                if np.isfinite(obj_new) and (obj_new < objective or errors_new.max() <= self.tolerance):
                    accepted = True
                    shrink = np.abs(dz).max() < 0.5 * radius
                    radius = radius if shrink else min(2 * radius, 4.0)
                else:
                    failures += 1
                    self.scene.set_state(state)
                    for a, fv in zip(self.actuators, f):
                        a.set_force(float(fv))
                    self.scene.commit()
                    radius = 0.5 * np.abs(dz).max()
                    if failures > self.max_solver_failures or radius <= self.step_tolerance:
                        break
            if not accepted:
                status = "optimum"
                break
            f, r, errors, objective = f_new, r_new, errors_new, obj_new
            fv, sv = self.violations()
            steps.append(InverseStep(f.copy(), objective, float(errors.max()), qp.kkt, fv, sv, radius,
                                     {"sensitivity": t_sens, "qp": t_qp, "forward": t_fwd, "reused": S.how}))
            if callback is not None:
                callback(steps[-1])
        else:
            if errors.max() <= self.tolerance:
                status = "reached"
        return InverseResult(status, self.forces(), self.strokes(), errors, objective, len(steps), steps,
                             time.perf_counter() - t_start)


class DynamicInverseSolver(InverseSolver):
    """Inverse actuation of one implicit-Euler step: the forces of the next step that bring the
    effectors to their goals at its end (SoftRobots.Inverse's per-time-step QP, iterated here to
    the converged step rather than taken once on its linearisation).

    Each :meth:`solve` takes the integrator one step forward: every trial re-takes the step from
    the checkpoint at the call's start with the trial forces, and the sensitivities are those of
    the step (:func:`~softsim.sensitivity.step_sensitivity`, xₙ and vₙ fixed). The integrator must
    converge its steps (``newton_iterations`` > 1 with a tolerance it meets).

    Parameters
    ----------
    integrator : ImplicitEuler
    goals, actuators, **options
        As :class:`InverseSolver`.
    """

    def __init__(self, integrator, goals, actuators, **options):
        super().__init__(integrator.scene, goals, actuators, **options)
        self.integrator = integrator
        self._start = None

    def sensitivity(self, inputs, outputs):
        from ..sensitivity import step_sensitivity
        return step_sensitivity(self.integrator, inputs, outputs)

    def apply(self, forces, where="inverse step: "):
        """Re-take the step from the call's checkpoint with every actuator driven at ``forces``."""
        self.integrator.restore(self._start)
        for a, f in zip(self.actuators, forces):
            a.set_force(float(f))
        return self.integrator.step()

    def solve(self, max_iterations=30, callback=None) -> InverseResult:
        """One time step whose forces meet the goals at its end (or come closest within bounds)."""
        self._start = self.integrator.checkpoint()
        return super().solve(max_iterations, callback)
