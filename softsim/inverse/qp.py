"""The per-step quadratic programme in actuator space and its optimality check.

    minimise   ½ zᵀ P z + qᵀ z
    subject to G z ≤ h,   lb ≤ z ≤ ub

solved with :mod:`qpsolvers` (backend ``daqp`` by default: the fastest of daqp, proxqp, clarabel
and osqp on these small dense problems, see ``benchmarks/bench_inverse.py``). :func:`kkt_residual`
measures the solution's optimality from its primal and dual values: stationarity
‖P z + q + Gᵀ λ + μ‖∞, primal feasibility, dual feasibility (λ ≥ 0 and the box multipliers' signs)
and complementarity, each relative to the problem's scale.
"""
from dataclasses import dataclass

import numpy as np

DEFAULT_BACKEND = "daqp"
#: tolerances that make the first-order backends as accurate as the active-set / interior-point ones
BACKEND_OPTIONS = {"osqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 20000, "verbose": False},
                   "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0}}


@dataclass
class QPSolution:
    """z, the multipliers (λ of G z ≤ h, μ of the box: μ > 0 at the upper bound, < 0 at the lower),
    the KKT residual and the backend's time."""

    z: np.ndarray
    multipliers: np.ndarray
    box_multipliers: np.ndarray
    kkt: float
    time: float
    backend: str


def kkt_residual(P, q, G, h, lb, ub, z, lam, mu) -> float:
    """The largest of the scaled KKT violations of a solution (see the module docstring)."""
    # relative to the objective's own scale (no absolute floor: an effector residual of 0.01 mm
    # makes q ~ 1e-9 in SI units, and a floor of 1 would hide any error)
    scale = max(float(np.abs(q).max(initial=0.0)), float(np.abs(P).max(initial=0.0)) * float(np.abs(z).max(initial=0.0)),
                1e-300)
    stat = P @ z + q + (G.T @ lam if len(lam) else 0.0) + mu
    viol = [np.abs(stat).max(initial=0.0) / scale]
    if len(h):
        slack = G @ z - h
        viol += [max(0.0, float(slack.max())), max(0.0, float(-lam.min())),
                 float(np.abs(lam * np.minimum(slack, 0.0)).max()) / scale]
    viol += [max(0.0, float((z - ub).max(initial=0.0))), max(0.0, float((lb - z).max(initial=0.0)))]
    up, low = mu > 0, mu < 0
    gap = np.concatenate([mu[up] * (ub[up] - z[up]), -mu[low] * (z[low] - lb[low])])
    viol.append(float(np.abs(gap[np.isfinite(gap)]).max(initial=0.0)) / scale)
    return float(max(viol))


def solve_qp(P, q, G, h, lb, ub, backend=DEFAULT_BACKEND) -> QPSolution:
    """Solve the QP with ``backend`` (a :mod:`qpsolvers` solver name); raise ``RuntimeError``
    naming the backend when it finds no solution."""
    import time
    import warnings

    import qpsolvers

    if backend not in qpsolvers.available_solvers:
        raise ValueError(f"QP backend {backend!r} is not installed (available: {qpsolvers.available_solvers})")
    G = np.zeros((0, len(q))) if G is None else np.asarray(G, float)
    h = np.zeros(0) if h is None else np.asarray(h, float)
    problem = qpsolvers.Problem(P, q, G if len(h) else None, h if len(h) else None, None, None, lb, ub)
    t0 = time.perf_counter()
    options = BACKEND_OPTIONS.get(backend, {})
    with warnings.catch_warnings():   # the sparse backends convert the small dense matrices: expected
        warnings.filterwarnings("ignore", message="Converted matrix")
        sol = qpsolvers.solve_problem(problem, solver=backend, **options)
    elapsed = time.perf_counter() - t0
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        raise RuntimeError(f"the {backend} QP backend found no solution of the inverse step's QP")
    z = np.asarray(sol.x, float)
    lam = np.zeros(len(h)) if sol.z is None or not len(h) else np.asarray(sol.z, float)
    mu = np.zeros(len(q)) if sol.z_box is None else np.asarray(sol.z_box, float)
    return QPSolution(z, lam, mu, kkt_residual(P, q, G, h, lb, ub, z, lam, mu), elapsed, backend)
