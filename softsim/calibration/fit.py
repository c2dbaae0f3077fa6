"""Fit material parameters to measured marker positions: Levenberg–Marquardt on the analytic
Jacobian, with Gauss–Newton uncertainty.

With residuals r(θ) = predicted − measured marker coordinates (mm; m of them) and θ the
unconstrained coordinates of the q parameters (:mod:`.parameters`: ln E, logit 2ν), each
iteration solves

    (JᵀJ + λ diag JᵀJ) δ = −Jᵀ r,     J = ∂r/∂θ (analytic: :class:`MarkerModel`)

and takes δ if it lowers ½‖r‖² (λ ÷ 3), else raises λ (× 4) and tries again from the same point.
It stops when the step changes no parameter by more than ``xtol`` (relative) or the cost by less
than ``ftol`` (relative).

Uncertainty (Gauss–Newton, at the optimum): σ̂² = ‖r‖² / (m − q) estimates the measurement
noise, Cov θ = σ̂² (JᵀJ)⁻¹; a parameter's standard deviation is |dv/dθ| σ_θ and its 95 % interval
v(θ ± t₀.₉₇₅,ₘ₋q σ_θ) (asymmetric in v, symmetric in θ). The fit is reported as not
identifiable (standard deviations infinite) when cond(JᵀJ) > :data:`IDENTIFIABILITY_CONDITION`
or √λ_min(JᵀJ) is below :data:`RELATIVE_SENSITIVITY_FLOOR` of the markers' motion: a direction
of the parameters that moves no marker (a common scale of every modulus under stroke-controlled
cables without gravity, for instance).
"""
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from ..errors import SolverDivergedError, InvertedElementError
from ..units import MM
from .measurements import Measurements
from .model import MarkerModel
from .parameters import set_parameters

#: cond(JᵀJ) above which the fitted parameters are reported as not identifiable from the data
IDENTIFIABILITY_CONDITION = 1e10
#: √λ_min(JᵀJ) (mm per unit θ) below this fraction of the markers' motion (mm): not identifiable
RELATIVE_SENSITIVITY_FLOOR = 1e-6
#: stream of the synthetic sensor noise (as the experiment's sensing stream)
SENSOR_STREAM = 2


@dataclass
class CalibrationResult:
    """What :func:`calibrate` found (values in SI; residuals in mm)."""

    parameters: list
    initial: np.ndarray
    values: np.ndarray
    std: np.ndarray
    interval95: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    sigma_mm: float
    rms_mm: float
    max_mm: float
    per_marker_rms_mm: dict
    iterations: int
    evaluations: int
    converged: bool
    identifiable: bool
    condition: float
    time: float
    stats: dict
    history: list = field(default_factory=list)
    truth: np.ndarray = None

    def to_dict(self) -> dict:
        rows = []
        for i, p in enumerate(self.parameters):
            row = {"name": p.name, "quantity": p.quantity, "unit": p.unit, "regions": list(p.regions),
                   "initial": float(self.initial[i]), "value": float(self.values[i]), "std": _finite(self.std[i]),
                   "interval95": [_finite(v) for v in self.interval95[i]]}
            if self.truth is not None:
                row["truth"] = float(self.truth[i])
                row["error_percent"] = float(100 * (self.values[i] / self.truth[i] - 1))
            rows.append(row)
        return {"parameters": rows, "residuals_mm": {"rms": self.rms_mm, "max": self.max_mm, "sigma": self.sigma_mm,
                                                     "per_marker_rms": self.per_marker_rms_mm},
                "correlation": [[_finite(v) for v in row] for row in np.round(self.correlation, 6)], "iterations": self.iterations,
                "evaluations": self.evaluations, "converged": self.converged, "identifiable": self.identifiable,
                "condition_JtJ": self.condition, "time_s": self.time, "cost": self.stats,
                "history": self.history}

    def table(self) -> str:
        """The fit as a plain-text table."""
        head = f"{'parameter':<12} {'initial':>12} {'fitted':>12} {'std':>10} {'95% interval':>27}"
        if self.truth is not None:
            head += f" {'truth':>12} {'error':>8}"
        lines = [head]
        for i, p in enumerate(self.parameters):
            lo, hi = self.interval95[i]
            fmt = (lambda v: f"{v:12.5g}")
            line = (f"{p.name:<12} {fmt(self.initial[i])} {fmt(self.values[i])} {self.std[i]:10.3g} "
                    f"[{lo:11.5g}, {hi:11.5g}]  ")
            if self.truth is not None:
                line += f" {fmt(self.truth[i])} {100 * (self.values[i] / self.truth[i] - 1):+7.3f}%"
            lines.append(line)
        lines.append(f"residuals: rms {self.rms_mm:.4f} mm, max {self.max_mm:.4f} mm, noise estimate "
                     f"{self.sigma_mm:.4f} mm; per marker rms 3-D distance (mm): " +
                     ", ".join(f"{k} {v:.3f}" for k, v in self.per_marker_rms_mm.items()))
        lines.append(f"{self.iterations} iterations, {self.evaluations} evaluations, {self.time:.2f} s"
                     f"{'' if self.converged else ' (NOT converged)'}"
                     f"{'' if self.identifiable else f'; NOT identifiable (cond JtJ {self.condition:.2g})'}")
        return "\n".join(lines)


def _finite(value):
    """A float, or None for inf/NaN (JSON has neither)."""
    value = float(value)
    return value if np.isfinite(value) else None


def _residuals(model, measurements, values, jacobian=True, commit=True):
    pred, jac = model.evaluate(values, jacobian, commit)
    obs = measurements.observed
    r = (pred - measurements.positions)[obs].ravel() / MM
    J = None
    if jacobian:
        dtheta = np.array([p.dvalue_dtheta(v) for p, v in zip(model.parameters, values)])
        J = (jac[obs] * dtheta).reshape(-1, len(values)) / MM
    return r, J


def calibrate(setup, measurements: Measurements, parameters, initial=None, max_iterations=30, xtol=1e-6,
              ftol=1e-8, truth=None, progress=None) -> CalibrationResult:
    """Fit ``parameters`` (list of :class:`MaterialParameter`) of ``setup`` to ``measurements``.

    ``initial``: starting values (default: the setup's current ones); ``truth``: known values to
    report the error against (synthetic data); ``progress``: a callable of (iteration, cost,
    values) for a live display."""
    t_start = time.perf_counter()
    model = MarkerModel(setup, parameters, measurements.markers,
                        [measurements.actuation_settings(i) for i in range(len(measurements.actuations))])
    values = model.values() if initial is None else np.array(initial, float)
    initial = values.copy()
    theta = np.array([p.to_theta(v) for p, v in zip(parameters, values)])
    r, J = _residuals(model, measurements, values)
    cost, lam, evaluations, history = 0.5 * r @ r, 1e-3, 1, []
    converged, it = False, 0
    history.append({"iteration": 0, "cost": float(cost), "values": values.tolist(), "lambda": lam})
    for it in range(1, max_iterations + 1):
        A, g = J.T @ J, J.T @ r
        gauss_newton = np.linalg.lstsq(A, -g, rcond=None)[0]
        gain = -(g @ gauss_newton + 0.5 * gauss_newton @ A @ gauss_newton)   # the Gauss–Newton model's
        damping = np.diag(np.maximum(np.diag(A), 1e-12 * max(float(np.max(np.diag(A))), 1e-300)))
        if gain <= ftol * cost:
            converged, it = True, it - 1   # the Gauss–Newton step itself would gain nothing: at the minimum
            break
        accepted = False
        while lam < 1e8:
            step = np.linalg.lstsq(A + lam * damping, -g, rcond=None)[0]
            trial_theta = theta + step
            trial = np.array([p.from_theta(t) for p, t in zip(parameters, trial_theta)])
            evaluations += 1
            try:
                r_t, _ = _residuals(model, measurements, trial, jacobian=False, commit=False)
                cost_t = 0.5 * r_t @ r_t
            except (SolverDivergedError, InvertedElementError):
                cost_t = np.inf
            if cost_t < cost:
                accepted = True
                break
            lam *= 4.0
        if not accepted:   # no damped step lowers the cost: a minimum to round-off, or a failure
            converged, it = bool(gain <= 1e-6 * cost), it - 1
            break
        # the trial's equilibria are the starting points: its Jacobian costs no Newton iteration
        model.accept()
        r, J = _residuals(model, measurements, trial)
        theta, values = trial_theta, trial
        cost_old, cost = cost, 0.5 * r @ r
        decrease = cost_old - cost
        lam = max(lam / 3.0, 1e-9)
        history.append({"iteration": it, "cost": float(cost), "values": values.tolist(), "lambda": lam})
        if progress:
            progress(it, cost, values)
        if np.max(np.abs(step)) < xtol or decrease <= ftol * cost_old:
            converged = True
            break
    set_parameters(setup.scene.body, parameters, values)   # a rejected trial may have left others
    return _result(model, measurements, parameters, initial, values, r, J, it, evaluations, converged,
                   time.perf_counter() - t_start, history, truth)


def _result(model, measurements, parameters, initial, values, r, J, iterations, evaluations, converged, elapsed,
            history, truth):
    m, q = len(r), len(parameters)
    dof = max(m - q, 1)
    sigma = float(np.sqrt(r @ r / dof))
    A = J.T @ J
    eig = np.linalg.eigvalsh(A)
    condition = float(eig[-1] / max(eig[0], 1e-300))
    # a direction is identifiable when the data constrain it (cond JᵀJ) and moving along it moves
    # the markers more than the solves' round-off: √λ_min above 1e-6 of the markers' motion (mm)
    motion = float(np.linalg.norm((model.last_prediction - model.rest)[measurements.observed])) / MM
    identifiable = bool(eig[0] > (RELATIVE_SENSITIVITY_FLOOR * motion) ** 2 and condition < IDENTIFIABILITY_CONDITION)
    cov_theta = sigma ** 2 * np.linalg.pinv(A) if identifiable else np.full((q, q), np.inf)
    sd_theta = np.sqrt(np.diag(cov_theta))
    theta = np.array([p.to_theta(v) for p, v in zip(parameters, values)])
    scale = np.array([p.dvalue_dtheta(v) for p, v in zip(parameters, values)])
    t95 = float(stats.t.ppf(0.975, dof))
    interval = np.array([[p.from_theta(t - t95 * s), p.from_theta(t + t95 * s)] if np.isfinite(s) else [0.0, np.inf]
                         for p, t, s in zip(parameters, theta, sd_theta)])
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_theta / np.outer(sd_theta, sd_theta)
    obs = measurements.observed
    dist = np.full(obs.shape, np.nan)
    dist[obs] = np.linalg.norm(r.reshape(-1, 3), axis=1)
    per_marker = {name: float(np.sqrt(np.nanmean(dist[:, k] ** 2))) for k, name in enumerate(measurements.markers)}
    stats_ = dict(model.stats)
    stats_["forward_solve_mean_s"] = stats_["solve_time"] / max(stats_["solves"], 1)
    stats_["sensitivity_mean_s"] = stats_["sensitivity_time"] / max(stats_["sensitivity_solves"], 1)
    return CalibrationResult(list(parameters), np.asarray(initial), np.asarray(values), np.abs(scale) * sd_theta,
                             interval, cov_theta * np.outer(scale, scale), corr, sigma,
                             float(np.sqrt(np.mean(r ** 2))), float(np.abs(r).max()), per_marker, iterations,
                             evaluations, converged, identifiable, condition, elapsed, stats_, history,
                             None if truth is None else np.asarray(truth, float))


def synthesize(setup, parameters, values, noise_mm=0.0, seed=0, actuations=None, markers=None,
               actuation_columns=None) -> Measurements:
    """Synthetic measurements of ``setup`` at parameter ``values``: the simulator's marker
    positions plus Gaussian sensor noise of ``noise_mm`` per coordinate (the experiment's
    motion-capture model, :class:`softsim.apps.experiment.measurement.MeasurementModel`), drawn from
    ``default_rng([seed, SENSOR_STREAM, actuation])``. ``actuations`` (in ``actuation_columns``,
    default the setup's) and ``markers`` (ids) default to the setup's bench experiment."""
    actuations = setup.default_actuations if actuations is None else np.asarray(actuations, float)
    markers = list(setup.markers) if markers is None else list(markers)
    columns = list(setup.actuation_columns if actuation_columns is None else actuation_columns)
    if actuations.ndim != 2 or actuations.shape[1] != len(columns):
        raise ValueError(f"actuations must be (a, {len(columns)}) for the columns {columns}, got shape {actuations.shape}")
    empty = Measurements(columns, actuations, markers,
                         np.zeros((len(actuations), len(markers), 3)), "synthetic")
    model = MarkerModel(setup, parameters, markers, [empty.actuation_settings(i) for i in range(len(actuations))])
    before = model.values()
    pred, _ = model.evaluate(np.asarray(values, float), jacobian=False)
    set_parameters(setup.scene.body, parameters, before)
    setup.reset()
    if noise_mm > 0:
        for a in range(len(actuations)):
            pred[a] += noise_mm * MM * np.random.default_rng([int(seed), SENSOR_STREAM, a]).standard_normal(pred[a].shape)
    empty.positions = pred
    return empty
