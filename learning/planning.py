"""Path tracking with a learned step model: reference paths, a sampling MPC planner, the closed loop.

Everything here is generic (no simulator): states are x = (y1 mm, y2 mm, theta deg), inputs
u = (l1 mm, l2 mm), and a *step model* is any callable ``step(states (n, 3), inputs (n, 2)) ->
next states (n, 3)`` (theta wrapped to (-180, 180]). Three kinds are built here:

* :func:`increment_step_model` -- from a model of the increment ``dx = f(l1, l2, theta)`` (the
  paper's eq 10; :meth:`learning.model.DynamicsModel.predict_increment` or a baseline);
* :class:`RigidStepTable` -- the measured outcome of each candidate input, for a robot whose
  step is the same rigid motion in its own frame wherever it starts (a planar robot on a uniform
  floor, or one with no floor): ``x[k+1] = x[k] (+) g(u)`` with g in the body frame. Built from
  one measured step per candidate, it predicts those candidates exactly from any state.

The reference (:class:`ReferencePath`) is time-indexed: waypoint k is where the robot should be
after k steps, at equal arc-length spacing along the path, with the path's tangent as the
reference heading. :class:`SamplingPlanner` is sampling MPC over a fixed candidate set: at step k
it predicts the next state for every candidate input, scores

    J = sum_{h=1..H} ||p_hat[k+h] - w[k+h]||^2 + (lambda * wrap(theta_hat[k+h] - psi[k+h]))^2

(p in mm, angles in rad, lambda = ``heading_weight_mm`` mm per rad) where steps h >= 2 continue
each branch greedily with its best candidate (only the ``beam`` best first steps are continued),
and applies the first input of the best branch.
:func:`run_closed_loop` applies it to a plant, measures the state after every real step and
replans; :func:`tracking_errors` scores the executed states against the reference.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .data import wrap_degrees
from .errors import DataError

#: Columns of a points file (:func:`read_points_csv`): planar positions in millimetres.
POINTS_COLUMNS = ("y1_mm", "y2_mm")
#: Points of the dense curve per waypoint spacing of the analytic paths (cross-track distances).
_CURVE_REFINEMENT = 16
#: Most waypoints of a reference path (one closed-loop step each: 100,000 steps are a day or more
#: of simulated gait; the path and its dense curve then hold ~30 MB).
MAX_WAYPOINTS = 100_000


# ----------------------------------------------------------------------------------------------
# reference paths

@dataclass(frozen=True)
class ReferencePath:
    """A time-indexed reference: where the robot should be after each step.

    Attributes
    ----------
    name : str
    waypoints : ndarray, shape (K+1, 2)
        Positions (mm); waypoint 0 is the start, waypoint k the target after k steps.
    headings_deg : ndarray, shape (K+1,)
        The path's tangent direction at each waypoint (deg), the reference heading.
    curve : ndarray, shape (M, 2)
        The path itself, densely (mm): cross-track distances are measured to this polyline.
    """

    name: str
    waypoints: np.ndarray
    headings_deg: np.ndarray
    curve: np.ndarray

    def __post_init__(self):
        w = np.asarray(self.waypoints, dtype=float)
        h = np.asarray(self.headings_deg, dtype=float)
        c = np.asarray(self.curve, dtype=float)
        if w.ndim != 2 or w.shape[1] != 2 or w.shape[0] < 2:
            raise ValueError(f"waypoints must have shape (K+1, 2) with K >= 1, got {w.shape}")
        if h.shape != (w.shape[0],):
            raise ValueError(f"headings_deg must have shape ({w.shape[0]},), got {h.shape}")
        if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] < 2:
            raise ValueError(f"curve must have shape (M, 2) with M >= 2, got {c.shape}")
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(h)) and np.all(np.isfinite(c))):
            raise ValueError("reference path has non-finite values")
        object.__setattr__(self, "waypoints", w)
        object.__setattr__(self, "headings_deg", wrap_degrees(h))
        object.__setattr__(self, "curve", c)

    @property
    def n_steps(self) -> int:
        """K: steps to reach the last waypoint."""
        return self.waypoints.shape[0] - 1

    @property
    def start_state(self) -> np.ndarray:
        """(y1 mm, y2 mm, theta deg): on the first waypoint, heading along the path."""
        return np.array([*self.waypoints[0], self.headings_deg[0]])

    @property
    def length_mm(self) -> float:
        return float(np.linalg.norm(np.diff(self.curve, axis=0), axis=1).sum())

    def target(self, k) -> tuple[np.ndarray, np.ndarray]:
        """Waypoints and headings of step indices ``k`` (clamped to the last waypoint: the robot
        should stay at the end)."""
        k = np.clip(np.asarray(k, dtype=int), 0, self.n_steps)
        return self.waypoints[k], self.headings_deg[k]


def line_path(length_mm: float, direction_deg: float = 0.0, spacing_mm: float = 10.0,
              start_mm=(0.0, 0.0)) -> ReferencePath:
    """A straight line of ``length_mm`` from ``start_mm`` along ``direction_deg``.

    The waypoints are ``ceil(length / spacing)`` equal steps (each at most ``spacing_mm``).
    """
    _check_positive(length_mm=length_mm, spacing_mm=spacing_mm)
    n = _step_count("line", length_mm, spacing_mm)
    d = np.array([math.cos(math.radians(direction_deg)), math.sin(math.radians(direction_deg))])
    s = np.linspace(0.0, length_mm, n + 1)
    start = np.asarray(start_mm, dtype=float)
    waypoints = start + s[:, None] * d
    return ReferencePath("line", waypoints, np.full(n + 1, float(direction_deg)), waypoints[[0, -1]])


def circle_path(radius_mm: float, centre_mm=None, spacing_mm: float = 10.0, turns: float = 1.0) -> ReferencePath:
    """A counter-clockwise circle (``turns`` times round).

    Parameters
    ----------
    radius_mm : float
    centre_mm : (float, float), optional
        Default ``(0, radius)``: the circle starts at the origin heading along +y1, as the robot
        does after a reset. It always starts at the point below the centre (angle -90 deg).
    spacing_mm : float
        Largest arc length between waypoints; the arc is split into equal steps.
    turns : float
        Fraction of full turns (1: once round).
    """
    _check_positive(radius_mm=radius_mm, spacing_mm=spacing_mm, turns=turns)
    centre = np.array([0.0, radius_mm] if centre_mm is None else centre_mm, dtype=float)
    arc = 2.0 * math.pi * radius_mm * turns
    n = _step_count("circle", arc, spacing_mm)

    def points(count):
        phi = -0.5 * math.pi + np.linspace(0.0, 2.0 * math.pi * turns, count)
        return centre + radius_mm * np.column_stack([np.cos(phi), np.sin(phi)]), phi

    waypoints, phi = points(n + 1)
    curve, _ = points(n * _CURVE_REFINEMENT + 1)
    return ReferencePath("circle", waypoints, np.degrees(phi + 0.5 * math.pi), curve)


def polyline_path(points_mm, spacing_mm: float = 10.0, name: str = "points") -> ReferencePath:
    """The polyline through ``points_mm`` (P, 2), resampled at equal arc-length steps.

    The reference heading is the direction of the segment each waypoint lies on (the last
    segment's at the end). Repeated consecutive points are dropped.
    """
    _check_positive(spacing_mm=spacing_mm)
    pts = np.asarray(points_mm, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (P, 2), got {pts.shape}")
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    pts = pts[np.concatenate([[True], seg > 0])]
    if pts.shape[0] < 2:
        raise ValueError("a path needs at least two distinct points")
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    n = _step_count(name, cum[-1], spacing_mm)
    s = np.linspace(0.0, cum[-1], n + 1)
    waypoints = np.column_stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])])
    segment = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg_len) - 1)
    d = np.diff(pts, axis=0)[segment]
    return ReferencePath(name, waypoints, np.degrees(np.arctan2(d[:, 1], d[:, 0])), pts)


def read_points_csv(path) -> np.ndarray:
    """Planar points (P, 2) in mm from a CSV with the header columns ``y1_mm,y2_mm``.

    Extra columns are ignored; blank lines and lines starting with ``#`` are skipped.

    Raises
    ------
    DataError
        The file is missing or unreadable, the header lacks a column, a field is not a finite
        number, or fewer than two distinct points remain. The message names the file and the
        line (1-based, the header is line 1).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataError(f"{path}: no such points file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{path}: cannot read the points file ({exc})") from None
    rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise DataError(f"{path}: empty points file; expected a header {','.join(POINTS_COLUMNS)} and rows in mm")
    header_line, header = rows[0]
    names = [h.strip() for h in next(csv.reader([header]))]
    missing = [c for c in POINTS_COLUMNS if c not in names]
    if missing:
        raise DataError(f"{path}:{header_line}: header {names} lacks column(s) {missing}; "
                        f"expected {','.join(POINTS_COLUMNS)} (millimetres)")
    cols = [names.index(c) for c in POINTS_COLUMNS]
    points = []
    for lineno, line in rows[1:]:
        fields = next(csv.reader([line]))
        if len(fields) != len(names):
            raise DataError(f"{path}:{lineno}: {len(fields)} fields, the header has {len(names)}")
        row = []
        for c in cols:
            try:
                value = float(fields[c])
            except ValueError:
                raise DataError(f"{path}:{lineno}: column {names[c]}: {fields[c].strip()!r} is not a number") from None
            if not math.isfinite(value):
                raise DataError(f"{path}:{lineno}: column {names[c]}: {fields[c].strip()!r} is not finite")
            row.append(value)
        points.append(row)
    pts = np.array(points, dtype=float).reshape(-1, 2)
    distinct = 1 + int(np.count_nonzero(np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0)) if len(pts) else 0
    if distinct < 2:
        raise DataError(f"{path}: {len(pts)} point(s), {distinct} distinct; a path needs at least two distinct points")
    return pts


def _step_count(name: str, length_mm: float, spacing_mm: float) -> int:
    """Equal steps of at most ``spacing_mm`` along ``length_mm``; a ValueError naming the path's
    length, its waypoint count and :data:`MAX_WAYPOINTS` when there would be more."""
    steps = math.ceil(length_mm / spacing_mm - 1e-9) if math.isfinite(length_mm / spacing_mm) else math.inf
    if steps + 1 > MAX_WAYPOINTS:
        raise ValueError(f"the {name} path is {length_mm:.6g} mm long: {steps + 1:.6g} waypoints at a spacing of "
                         f"{spacing_mm:g} mm, more than the limit of {MAX_WAYPOINTS:,} (one step each); shorten the "
                         "path or widen the spacing")
    return max(1, steps)


def _check_positive(**values):
    for name, value in values.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


# ----------------------------------------------------------------------------------------------
# step models

StepModel = Callable[[np.ndarray, np.ndarray], np.ndarray]


def increment_step_model(predict_increment: Callable[[np.ndarray], np.ndarray]) -> StepModel:
    """A step model from an increment model ``predict_increment(Z (n, 3)) -> dx (n, 3)``.

    ``Z = (l1 mm, l2 mm, theta deg)`` (eq 10 of the paper); the next state is ``x + dx``, theta
    wrapped.
    """
    def step(states, inputs):
        states = np.atleast_2d(np.asarray(states, dtype=float))
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        Z = np.column_stack([inputs, wrap_degrees(states[:, 2])])
        nxt = states + np.asarray(predict_increment(Z), dtype=float).reshape(-1, 3)
        nxt[:, 2] = wrap_degrees(nxt[:, 2])
        return nxt
    return step


def lattice_increment_model(model) -> Callable[[np.ndarray], np.ndarray]:
    """Exact, fast ``predict_increment`` of a lattice model, for the planner's many candidates.

    A Gaussian on a regular lattice factorises over the axes, ``exp(-||z - mu||^2 / eta^2) =
    prod_d exp(-(z_d - mu_d)^2 / eta^2)``, so ``W^T S(z)`` is a chain of small per-axis
    contractions (n x points-per-axis work per axis) instead of a sum over every node. The result
    is the dense (reference) evaluation of :meth:`learning.rbf.RBFLattice.activations`; the
    model's own sparse evaluation drops the units beyond ``cutoff`` widths (below exp(-16) at
    the default 4), so the two agree to that truncation.

    Parameters
    ----------
    model : learning.model.DynamicsModel
        Its ``lattice``, ``weights``, ``ts`` and normalisers.

    Returns
    -------
    callable
        ``predict_increment(Z (n, q)) -> (n, p)`` in the units of ``model.predict_increment``.
    """
    lattice = model.lattice
    axes = [lattice.axis_values(d) for d in range(lattice.dim)]
    weights = np.asarray(model.weights, dtype=float).reshape(*[len(a) for a in axes], -1)
    inv_width2 = 1.0 / lattice.width ** 2

    def predict_increment(Z):
        Zn = np.atleast_2d(model.normalise_inputs(Z))
        n, q = Zn.shape

        def act(d):
            return np.exp(-((Zn[:, d, None] - axes[d][None, :]) ** 2) * inv_width2)
        out = np.tensordot(act(q - 1), weights, axes=([1], [q - 1]))   # (n, n_0 .. n_{q-2}, p)
        for d in range(q - 2, -1, -1):  # contract the last remaining lattice axis each time
            out = np.einsum("nk,n...kp->n...p", act(d), out)
        d = model.ts * out
        return d if model.state_normalizer is None else model.state_normalizer.inverse_transform_increment(d)
    return predict_increment


def body_increments(start_states, end_states) -> np.ndarray:
    """Each step's motion in the frame of its start pose: (forward mm, left mm, turn deg), (n, 3)."""
    a = np.atleast_2d(np.asarray(start_states, dtype=float))
    b = np.atleast_2d(np.asarray(end_states, dtype=float))
    th = np.radians(a[:, 2])
    d = b[:, :2] - a[:, :2]
    forward = np.cos(th) * d[:, 0] + np.sin(th) * d[:, 1]
    left = -np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1]
    return np.column_stack([forward, left, wrap_degrees(b[:, 2] - a[:, 2])])


def compose(states, increments) -> np.ndarray:
    """Apply body-frame increments (n, 3) (see :func:`body_increments`) to poses (n, 3)."""
    x = np.atleast_2d(np.asarray(states, dtype=float))
    g = np.atleast_2d(np.asarray(increments, dtype=float))
    th = np.radians(x[:, 2])
    out = np.empty(np.broadcast_shapes(x.shape, g.shape))
    out[:, 0] = x[:, 0] + np.cos(th) * g[:, 0] - np.sin(th) * g[:, 1]
    out[:, 1] = x[:, 1] + np.sin(th) * g[:, 0] + np.cos(th) * g[:, 1]
    out[:, 2] = wrap_degrees(x[:, 2] + g[:, 2])
    return out


class RigidStepTable:
    """Exact outcomes of a fixed set of inputs for a robot whose step is a rigid motion in its frame.

    Parameters
    ----------
    inputs : ndarray, shape (N, 2)
        The tabulated inputs (mm), distinct rows.
    increments : ndarray, shape (N, 3)
        Their body-frame motion (forward mm, left mm, turn deg), e.g. :func:`body_increments`
        of one measured step each.

    Notes
    -----
    Calling the table predicts ``compose(x, increments[i])`` for input rows equal (bit for bit)
    to tabulated row i; any other input raises ``ValueError`` -- the table knows nothing between
    its rows.
    """

    def __init__(self, inputs, increments):
        self.inputs = np.asarray(inputs, dtype=float).reshape(-1, 2)
        self.increments = np.asarray(increments, dtype=float).reshape(-1, 3)
        if self.inputs.shape[0] != self.increments.shape[0]:
            raise ValueError(f"{self.inputs.shape[0]} inputs but {self.increments.shape[0]} increments")
        if np.unique(self.inputs, axis=0).shape[0] != self.inputs.shape[0]:
            raise ValueError("the tabulated inputs must be distinct")

    @classmethod
    def from_steps(cls, inputs, start_states, end_states) -> "RigidStepTable":
        """The table of measured steps: ``inputs[i]`` took the robot from ``start_states[i]`` to ``end_states[i]``."""
        return cls(inputs, body_increments(start_states, end_states))

    def lookup(self, inputs) -> np.ndarray:
        """Row index of each input (n,) in the table; ``ValueError`` for an input it does not hold."""
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        both = np.concatenate([self.inputs, inputs])
        _, inverse = np.unique(both, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        row_of_unique = np.full(inverse.max() + 1, -1)
        row_of_unique[inverse[: len(self.inputs)]] = np.arange(len(self.inputs))
        rows = row_of_unique[inverse[len(self.inputs):]]
        if np.any(rows < 0):
            bad = inputs[np.flatnonzero(rows < 0)[0]]
            raise ValueError(f"input {bad.tolist()} mm is not in the table of {len(self.inputs)} inputs")
        return rows

    def __call__(self, states, inputs) -> np.ndarray:
        return compose(states, self.increments[self.lookup(inputs)])


# ----------------------------------------------------------------------------------------------
# the planner

def candidate_inputs(low_mm: float, high_mm: float, grid: int = 11, samples: int = 0, seed: int = 0) -> np.ndarray:
    """The candidate inputs of the planner: a ``grid`` x ``grid`` lattice of ``[low, high]^2``
    (corners included; 0: none) and ``samples`` more drawn uniformly (``default_rng(seed)``), (N, 2) mm."""
    if not high_mm > low_mm:
        raise ValueError(f"high_mm ({high_mm}) must exceed low_mm ({low_mm})")
    if grid == 1 or grid < 0 or samples < 0 or grid + samples == 0:
        raise ValueError(f"need grid = 0 or >= 2 and samples >= 0, not both 0; got grid={grid}, samples={samples}")
    parts = []
    if grid:
        g = np.linspace(low_mm, high_mm, grid)
        parts.append(np.array(np.meshgrid(g, g, indexing="ij")).reshape(2, -1).T)
    if samples:
        parts.append(np.random.default_rng(seed).uniform(low_mm, high_mm, (samples, 2)))
    return np.unique(np.concatenate(parts), axis=0)


@dataclass(frozen=True)
class PlannedStep:
    """The planner's choice at one step: ``input`` (mm), the ``predicted`` next state, the branch ``cost``."""

    input: np.ndarray
    predicted: np.ndarray
    cost: float


class SamplingPlanner:
    """Sampling MPC over a fixed set of candidate inputs (see the module docstring for J).

    Parameters
    ----------
    step_model : callable
        ``step(states (n, 3), inputs (n, 2)) -> next states (n, 3)``, mm and deg.
    candidates : ndarray, shape (N, 2)
        Inputs the planner may apply (mm), e.g. :func:`candidate_inputs`.
    horizon : int
        H >= 1 steps scored; steps 2..H continue each branch with its best candidate.
    heading_weight_mm : float
        lambda, mm of position error worth one radian of heading error (0: position only).
    beam : int
        With H >= 2, only the ``beam`` first inputs of lowest first-step cost are continued
        (0: all N). A plan costs N + beam * N * (H - 1) model evaluations.
    """

    def __init__(self, step_model: StepModel, candidates, horizon: int = 1, heading_weight_mm: float = 10.0,
                 beam: int = 24):
        self.step_model = step_model
        self.candidates = np.asarray(candidates, dtype=float).reshape(-1, 2)
        if self.candidates.shape[0] == 0:
            raise ValueError("the planner needs at least one candidate input")
        if int(horizon) < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        if not (math.isfinite(heading_weight_mm) and heading_weight_mm >= 0):
            raise ValueError(f"heading_weight_mm must be finite and >= 0, got {heading_weight_mm}")
        if int(beam) < 0:
            raise ValueError(f"beam must be >= 0, got {beam}")
        self.horizon = int(horizon)
        self.heading_weight_mm = float(heading_weight_mm)
        self.beam = int(beam)

    def stage_cost(self, states, reference: ReferencePath, k: int) -> np.ndarray:
        """Cost of being in ``states`` (n, 3) after step ``k`` (the target is waypoint k)."""
        w, psi = reference.target(k)
        pos = np.sum((states[:, :2] - w) ** 2, axis=1)
        heading = np.radians(wrap_degrees(states[:, 2] - psi))
        return pos + (self.heading_weight_mm * heading) ** 2

    def plan(self, state, reference: ReferencePath, k: int) -> PlannedStep:
        """The input to apply at step ``k`` (from ``state``, towards waypoint k + 1)."""
        n = self.candidates.shape[0]
        state = np.asarray(state, dtype=float).reshape(1, 3)
        first = self._predict(np.repeat(state, n, axis=0), self.candidates)
        cost = self.stage_cost(first, reference, k + 1)
        if self.horizon == 1:
            i = int(np.argmin(cost))
            return PlannedStep(self.candidates[i].copy(), first[i].copy(), float(cost[i]))
        kept = np.argsort(cost, kind="stable")[: self.beam] if 0 < self.beam < n else np.arange(n)
        m = kept.size
        total, branch, rows = cost[kept].copy(), first[kept], np.arange(m)
        for h in range(2, self.horizon + 1):
            nxt = self._predict(np.repeat(branch, n, axis=0), np.tile(self.candidates, (m, 1))).reshape(m, n, 3)
            c = self.stage_cost(nxt.reshape(-1, 3), reference, k + h).reshape(m, n)
            best = np.argmin(c, axis=1)
            total = total + c[rows, best]
            branch = nxt[rows, best]
        i = int(kept[np.argmin(total)])
        return PlannedStep(self.candidates[i].copy(), first[i].copy(), float(total[np.argmin(total)]))

    def _predict(self, states, inputs):
        out = np.asarray(self.step_model(states, inputs), dtype=float)
        if out.shape != states.shape:
            raise ValueError(f"the step model returned shape {out.shape} for {states.shape} states")
        if not np.all(np.isfinite(out)):
            raise ValueError("the step model predicted non-finite states")
        return out


# ----------------------------------------------------------------------------------------------
# the closed loop and its score

@dataclass
class ClosedLoopResult:
    """What one closed-loop run executed.

    Attributes
    ----------
    inputs : ndarray (K, 2) mm, applied at steps 0..K-1
    states : ndarray (K+1, 3) measured states (mm, mm, deg); states[0] the start
    predicted : ndarray (K, 3) the planner's prediction of states[1:]
    plan_wall_s, step_wall_s : ndarray (K,) seconds spent planning and stepping the plant
    """

    inputs: np.ndarray
    states: np.ndarray
    predicted: np.ndarray
    plan_wall_s: np.ndarray
    step_wall_s: np.ndarray
    extra: dict = field(default_factory=dict)


def run_closed_loop(planner: SamplingPlanner, plant_step: Callable[[np.ndarray], np.ndarray], start_state,
                    reference: ReferencePath, n_steps: int | None = None,
                    on_step: Callable[[int, np.ndarray, np.ndarray, np.ndarray], None] | None = None,
                    clock: Callable[[], float] | None = None) -> ClosedLoopResult:
    """Plan, apply, measure, replan: ``n_steps`` (default ``reference.n_steps``) real steps.

    Parameters
    ----------
    planner : SamplingPlanner
    plant_step : callable
        ``plant_step(u (2,) mm) -> measured state (3,)`` after the step (mm, mm, deg).
    start_state : (3,)
        The plant's state before the first step.
    on_step : callable, optional
        ``on_step(k, state_before, input, state_after)`` after every real step (to write results
        as they come).
    clock : callable, optional
        Time source (default ``time.perf_counter``).
    """
    import time

    clock = clock or time.perf_counter
    n_steps = reference.n_steps if n_steps is None else int(n_steps)
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    x = np.asarray(start_state, dtype=float).copy()
    states, inputs, predicted, t_plan, t_step = [x.copy()], [], [], [], []
    for k in range(n_steps):
        t0 = clock()
        choice = planner.plan(x, reference, k)
        t1 = clock()
        x_new = np.asarray(plant_step(choice.input), dtype=float).reshape(3)
        t2 = clock()
        if on_step is not None:
            on_step(k, x, choice.input, x_new)
        inputs.append(choice.input)
        predicted.append(choice.predicted)
        states.append(x_new)
        t_plan.append(t1 - t0)
        t_step.append(t2 - t1)
        x = x_new
    return ClosedLoopResult(np.array(inputs), np.array(states), np.array(predicted), np.array(t_plan),
                            np.array(t_step))


def distance_to_curve(points, curve) -> np.ndarray:
    """Shortest distance (mm) of each point (n, 2) to the polyline ``curve`` (M, 2)."""
    p = np.atleast_2d(np.asarray(points, dtype=float))[:, None, :]
    a, b = curve[:-1][None], curve[1:][None]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=2), 1e-300), 0.0, 1.0)
    nearest = a + t[..., None] * ab
    return np.sqrt(np.min(np.sum((p - nearest) ** 2, axis=2), axis=1))


def tracking_errors(states, reference: ReferencePath) -> dict:
    """Tracking error of executed states (K+1, 3) against the reference (steps 1..K).

    Returns
    -------
    dict
        ``position_rms_mm``, ``position_max_mm``, ``final_position_mm`` (distance to waypoint k
        after step k), ``cross_track_rms_mm``, ``cross_track_max_mm`` (distance to the path),
        ``heading_rms_deg``, ``heading_max_deg`` (against the reference heading), ``steps``.
    """
    states = np.asarray(states, dtype=float)
    k = np.arange(1, states.shape[0])
    if k.size == 0:
        raise ValueError("no executed steps to score")
    w, psi = reference.target(k)
    pos = np.linalg.norm(states[1:, :2] - w, axis=1)
    cross = distance_to_curve(states[1:, :2], reference.curve)
    head = np.abs(wrap_degrees(states[1:, 2] - psi))
    rms = lambda v: float(np.sqrt(np.mean(v ** 2)))  # noqa: E731
    return {"steps": int(k.size), "position_rms_mm": rms(pos), "position_max_mm": float(pos.max()),
            "final_position_mm": float(pos[-1]), "cross_track_rms_mm": rms(cross),
            "cross_track_max_mm": float(cross.max()), "heading_rms_deg": rms(head),
            "heading_max_deg": float(head.max())}
