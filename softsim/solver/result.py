"""Diagnostics returned by every solve."""
from dataclasses import dataclass, field


@dataclass
class SolveResult:
    """What a solve did.

    Attributes
    ----------
    converged : bool
    iterations : int
        Newton iterations in total (all load steps).
    residual_history : list of float
        Relative residual after each iteration (the first entry is the initial residual).
    energy : float
        Total potential energy at the solution, J.
    time : float
        Wall time of the solve, s.
    load_steps : int
        Number of load increments used (1 when the full load converged at once).
    projected_iterations : int
        Iterations whose Hessian was indefinite and was projected to SPD per element.
    factorizations : int
        Iterations that assembled and factorised a matrix.
    reused_factorizations : int
        Iterations that took their step with a stored factorisation of an earlier iteration or
        step (``linear_solver="stale"``, :mod:`softsim.solver.strategy.stale`).
    relaxed_steps : int
        Iterations whose step the watchdog line search took without Armijo's decrease
        (:class:`~softsim.solver.newton.Newton`'s ``watchdog_steps``).
    watchdog_returns : int
        Times the watchdog went back to where its relaxed steps began (they did not pay off).
    multipliers : dict
        Lagrange multiplier of each constraint by name (e.g. cable tension in N).
    accuracy : float
        An implicit step's accuracy estimate: the relative residual of its equations after its
        iterations (unbalanced force over the step's force scale, inertial force included);
        ``converged`` says whether it met the integrator's ``accuracy``. NaN for static solves.
    """

    converged: bool = False
    iterations: int = 0
    residual_history: list = field(default_factory=list)
    energy: float = float("nan")
    time: float = 0.0
    load_steps: int = 1
    projected_iterations: int = 0
    factorizations: int = 0
    reused_factorizations: int = 0
    relaxed_steps: int = 0
    watchdog_returns: int = 0
    multipliers: dict = field(default_factory=dict)
    accuracy: float = float("nan")

    @property
    def residual(self) -> float:
        return self.residual_history[-1] if self.residual_history else float("nan")

    def __str__(self):
        state = "converged" if self.converged else "NOT converged"
        return (f"{state} in {self.iterations} Newton iterations ({self.load_steps} load step(s), "
                f"{self.projected_iterations} projected), residual {self.residual:.2e}, "
                f"energy {self.energy:.6g} J, {self.time * 1e3:.1f} ms")
