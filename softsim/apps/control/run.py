"""A control run: plan with each step model, drive the robot closed loop, score and write it all.

For each planner in turn (the ``oracle`` first, then the learned models) the robot is reset to
the reference's start pose and driven for K steps by :func:`learning.planning.run_closed_loop`:
plan with the model, apply the input to the robot, measure the state, replan. All planners
choose among the same candidate inputs (:func:`learning.planning.candidate_inputs`, seeded), so
they differ only in what they predict: the oracle's predictions are the simulator's own
(:func:`softsim.apps.control.plant.simulate_step_table`).

Files in the output folder, written as the run goes (a long run can be watched and a killed one
keeps what it finished):

``trajectories/PLANNER.csv`` (+ ``.json``)
    the executed trajectory, one row per step as it happens, in the trajectory format of
    :mod:`learning.data` (mm, deg; ``softsim train`` reads it); if the robot cannot take a step
    (``ActuationError``, a diverged solve) the file ends at the last measured state, the failure
    is recorded in ``control.json`` and the next planner runs;
``reference.csv``
    the waypoints: ``step,y1_mm,y2_mm,heading_deg``;
``control.json``
    settings, the candidates' count, the oracle's cost and whether it predicted its own executed
    steps exactly (``oracle.exact``), and per finished planner its errors (rewritten after every
    planner);
``control.md``, ``control.csv``
    the table (:mod:`softsim.apps.control.report`), after every planner;
``oracle_table.npz``
    the oracle's simulated steps (inputs, body-frame increments), once they are all simulated;
``path.png``
    the figure (:func:`softsim.apps.control.figures.plot_tracking`), at the end.

Resuming (``resume=True``, what the experiment's control stage does): ``control.json`` carries a
fingerprint of everything that decides the results (reference, settings, steps, the plant's
settings, the planners and the caller's ``identity`` of the models). A run into a folder whose
``control.json`` has the same fingerprint keeps what was finished -- the oracle's table and every
planner whose trajectory file is complete -- and runs only the rest; any other content of the
folder is replaced.
"""
from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ...errors import SoftsimError
from .report import ORACLE, with_oracle_ratio, write_json, write_table

#: Target of issue 14: the DL-planned path within this factor of the oracle's tracking error.
DL_TARGET_FACTOR = 2.0
#: The oracle counts as exact when its one-step predictions of the executed steps are within
#: these RMS errors (the inchworm: 2e-7 mm, 1e-7 deg; ``control.json`` oracle ``exact``).
ORACLE_EXACT_MM, ORACLE_EXACT_DEG = 1e-3, 1e-3


@dataclass(frozen=True)
class PlannerSettings:
    """How every planner of a run plans (shared, so the planners differ only in their model).

    Attributes
    ----------
    input_low_mm, input_high_mm : float
        The allowed box of both cable pulls (mm).
    grid : int
        Candidate inputs on a ``grid`` x ``grid`` lattice of the box (0: none).
    samples : int
        Further candidates drawn uniformly in the box (``seed``).
    seed : int
    horizon : int
        Steps scored ahead (see :class:`learning.planning.SamplingPlanner`).
    heading_weight_mm : float
        Millimetres of position error worth one radian of heading error.
    beam : int
        First inputs continued over the horizon (0: all).
    """

    input_low_mm: float = 0.0
    input_high_mm: float = 30.0
    grid: int = 11
    samples: int = 80
    seed: int = 0
    horizon: int = 2
    heading_weight_mm: float = 10.0
    beam: int = 24

    def candidates(self) -> np.ndarray:
        from learning.planning import candidate_inputs

        return candidate_inputs(self.input_low_mm, self.input_high_mm, self.grid, self.samples, self.seed)


def run_control(reference, step_models: dict, plant, out_dir, settings: PlannerSettings = PlannerSettings(),
                n_steps: int | None = None, oracle: bool = True, record: dict | None = None,
                log=None, dpi: int = 110, resume: bool = False, identity: str = "",
                figure: bool = True) -> dict:
    """Track ``reference`` closed loop with each step model (and the oracle); write the results.

    Parameters
    ----------
    reference : learning.planning.ReferencePath
    step_models : dict name -> step model
        In table order (e.g. ``{"DL": ..., "gpr": ...}``).
    plant : softsim.apps.control.plant.RobotPlant
    out_dir : path-like
    settings : PlannerSettings
    n_steps : int, optional
        Real steps per planner (default: the reference's K).
    oracle : bool
        Also run the simulator-planned oracle (first).
    record : dict, optional
        Anything else to keep in ``control.json`` (model file, robot settings, command line).
    log : callable, optional
        ``log(message)`` for progress lines (default: stderr).
    resume : bool
        Keep what a previous run with the same fingerprint finished in ``out_dir`` (see the
        module docstring); otherwise every planner runs.
    identity : str
        Identifies the step models beyond their names (e.g. a hash of the model files), part of
        the fingerprint.
    figure : bool
        Draw ``path.png`` at the end.

    Returns
    -------
    dict
        The summary written to ``control.json``: ``rows`` (the table), ``runs`` (per planner),
        ``oracle`` (its cost), ``settings``, ``target``, ``fingerprint``, ``resumed`` (the planners
        taken from the previous run).
    """
    from learning.data import TrajectoryCSVWriter
    from learning.planning import SamplingPlanner, run_closed_loop, tracking_errors

    from .figures import plot_tracking
    from .plant import simulate_step_table

    log = log or (lambda message: print(f"[control] {message}", file=sys.stderr, flush=True))
    out = Path(out_dir)
    (out / "trajectories").mkdir(parents=True, exist_ok=True)
    n_steps = reference.n_steps if n_steps is None else int(n_steps)
    candidates = settings.candidates()
    _write_reference(reference, out / "reference.csv")
    names = ([ORACLE] if oracle else []) + list(step_models)
    fingerprint = run_fingerprint(reference, settings, n_steps, getattr(plant, "settings", {}), names, identity)
    previous = _previous_run(out, fingerprint) if resume else None
    summary = {"reference": {"name": reference.name, "waypoints": int(len(reference.waypoints)),
                             "length_mm": reference.length_mm, "spacing_mm": _spacing(reference)},
               "steps": n_steps, "settings": asdict(settings), "candidates": int(len(candidates)),
               "record": dict(record or {}), "fingerprint": fingerprint, "oracle": None, "runs": {}, "rows": [],
               "resumed": [], "status": "running"}
    runs = {}
    if previous is not None:   # keep the finished planners (their trajectory files are complete)
        for name, run in previous["summary"].get("runs", {}).items():
            finished = _finished_run(out, name, run, n_steps)
            if name in names and finished is not None:
                runs[name] = finished
                summary["runs"][name] = run
                summary["resumed"].append(name)
        summary["rows"] = with_oracle_ratio([_row(n, r) for n, r in runs.items() if "states" in r])
    if not (out / "trajectories").is_dir():
        (out / "trajectories").mkdir(parents=True)
    write_json(summary, out / "control.json")

    models = dict(step_models)
    if oracle:
        table = None if previous is None else previous["oracle_table"]
        if table is not None:
            summary["oracle"] = previous["summary"]["oracle"]
            log(f"oracle: {len(candidates)} simulated candidate steps kept from the previous run")
        else:
            log(f"oracle: simulating {len(candidates)} candidate steps")
            every = max(1, len(candidates) // 10)
            table, cost = simulate_step_table(plant, candidates, reference.start_state,
                                              progress=lambda i, n: i % every == 0 and log(f"oracle: {i}/{n} simulated"))
            summary["oracle"] = {**cost, "method": "one simulated step per candidate from rest, moved rigidly to each "
                                                   "state (exact for a rigid-invariant gait step)"}
            _save_oracle_table(table, out / ORACLE_TABLE)
        write_json(summary, out / "control.json")
        models = {ORACLE: table, **models}

    for name, model in models.items():
        if name in runs:
            log(f"{name}: kept from the previous run")
            continue
        planner = SamplingPlanner(model, candidates, settings.horizon, settings.heading_weight_mm, settings.beam)
        x0 = plant.reset(reference.start_state)
        path = out / "trajectories" / f"{name}.csv"
        if path.exists():
            path.unlink()
        meta = {"source": "softsim control", "planner": name, "reference": reference.name,
                "settings": asdict(settings), "robot": getattr(plant, "settings", {})}
        writer = TrajectoryCSVWriter(path, meta)
        every = max(1, n_steps // 10)
        last = {"steps": 0, "state": x0}   # the last measured state, to end the file if the robot fails

        def on_step(k, x, u, x_new, _name=name, _writer=writer, _last=last):
            _writer.append(k, u[0], u[1], x[0], x[1], x[2])
            _last.update(steps=k + 1, state=x_new)
            if (k + 1) % every == 0:
                log(f"{_name}: step {k + 1}/{n_steps}")

        t0 = time.perf_counter()
        try:
            result = run_closed_loop(planner, plant.step, x0, reference, n_steps, on_step=on_step)
        except SoftsimError as exc:  # the robot could not take a step: keep what was executed
            failure = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            log(f"{name}: stopped: {failure}")
            writer.finish(last["steps"], *last["state"])   # the steps it executed, a whole trajectory file
            runs[name] = {"failure": failure, "executed_steps": last["steps"], "csv": str(path)}
            summary["runs"][name] = runs[name]
            write_json(summary, out / "control.json")
            continue
        final = result.states[-1]
        writer.finish(n_steps, final[0], final[1], final[2])
        errors = tracking_errors(result.states, reference)
        pred = _prediction_errors(result.predicted, result.states[1:])
        runs[name] = {"states": result.states, **errors, **pred,
                      "plan_ms": float(np.median(result.plan_wall_s) * 1e3),
                      "robot_s": float(np.median(result.step_wall_s)), "wall_s": time.perf_counter() - t0,
                      "csv": str(path)}
        if name == ORACLE:  # the premise of the table, checked on every executed step
            exact = pred["prediction_rms_mm"] <= ORACLE_EXACT_MM and pred["prediction_rms_deg"] <= ORACLE_EXACT_DEG
            summary["oracle"]["exact"] = bool(exact)
            if not exact:
                log(f"warning: the oracle mispredicted its own steps by {pred['prediction_rms_mm']:.3g} mm, "
                    f"{pred['prediction_rms_deg']:.3g} deg RMS: this robot's step is not the same rigid motion from "
                    "every state (history, a floor), so the oracle is not exact here")
        summary["runs"][name] = {k: v for k, v in runs[name].items() if k != "states"}
        summary["rows"] = with_oracle_ratio([_row(n, r) for n, r in runs.items() if "states" in r])
        write_json(summary, out / "control.json")
        write_table(summary["rows"], out, _caption(reference, settings, n_steps, len(candidates)))
        log(f"{name}: position RMS {errors['position_rms_mm']:.3g} mm, heading RMS {errors['heading_rms_deg']:.3g} deg")

    done = {n: r["states"] for n, r in runs.items() if "states" in r}
    if done and figure:
        summary["figure"] = str(plot_tracking(reference, done, out / "path.png", dpi=dpi))
    summary["target"] = _target(summary["rows"])
    summary["status"] = "done"
    write_json(summary, out / "control.json")
    write_table(summary["rows"], out, _caption(reference, settings, n_steps, len(candidates)) +
                ("\n\n" + summary["target"]["text"] if summary["target"] else ""))
    return summary


#: The oracle's simulated steps in a control folder (kept for a resumed run).
ORACLE_TABLE = "oracle_table.npz"


def run_fingerprint(reference, settings: PlannerSettings, n_steps: int, plant_settings: dict, planners,
                    identity: str = "") -> str:
    """SHA-256 of what decides a control run's results (see :func:`run_control`'s ``resume``)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(reference.waypoints, dtype=float).tobytes())
    h.update(np.ascontiguousarray(reference.headings_deg, dtype=float).tobytes())
    h.update(json.dumps({"reference": reference.name, "settings": asdict(settings), "steps": int(n_steps),
                         "plant": plant_settings, "planners": list(planners), "identity": identity},
                        sort_keys=True, default=str).encode())
    return h.hexdigest()


def _previous_run(out: Path, fingerprint: str):
    """The previous run's summary and oracle table in ``out`` when its fingerprint matches, else None."""
    from learning.planning import RigidStepTable

    try:
        summary = json.loads((out / "control.json").read_text())
    except (OSError, ValueError):
        return None
    if summary.get("fingerprint") != fingerprint:
        return None
    table = None
    if summary.get("oracle") and (out / ORACLE_TABLE).is_file():
        try:
            with np.load(out / ORACLE_TABLE, allow_pickle=False) as f:
                table = RigidStepTable(f["inputs"], f["increments"])
        except (OSError, ValueError, KeyError):
            table = None
    return {"summary": summary, "oracle_table": table}


def _finished_run(out: Path, name: str, run: dict, n_steps: int):
    """A previous planner's run with its states (from its trajectory file), or None if unfinished."""
    from learning.data import read_trajectory
    from learning.errors import DataError

    path = out / "trajectories" / f"{name}.csv"
    if "failure" in run:   # deterministic: the same planner fails again at the same step
        return dict(run) if path.is_file() else None
    if "position_rms_mm" not in run:
        return None
    try:
        traj = read_trajectory(path)
    except DataError:
        return None
    if traj.n_steps != n_steps:
        return None
    return {**run, "states": np.asarray(traj.states, dtype=float)}


def _save_oracle_table(table, path: Path) -> None:
    import io

    from tiruntime.atomic import atomic_write

    buf = io.BytesIO()
    np.savez(buf, inputs=table.inputs, increments=table.increments)
    atomic_write(path, buf.getvalue())


def _row(name, run) -> dict:
    keys = ("steps", "position_rms_mm", "position_max_mm", "final_position_mm", "cross_track_rms_mm",
            "heading_rms_deg", "prediction_rms_mm", "prediction_rms_deg", "plan_ms", "robot_s")
    return {"planner": name, **{k: run[k] for k in keys}}


def _prediction_errors(predicted, measured) -> dict:
    from learning.data import wrap_degrees

    d = np.linalg.norm(predicted[:, :2] - measured[:, :2], axis=1)
    a = wrap_degrees(predicted[:, 2] - measured[:, 2])
    return {"prediction_rms_mm": float(np.sqrt(np.mean(d ** 2))), "prediction_rms_deg": float(np.sqrt(np.mean(a ** 2)))}


def _target(rows) -> dict | None:
    by_name = {r["planner"]: r for r in rows}
    if "DL" not in by_name or ORACLE not in by_name or by_name[ORACLE]["position_rms_mm"] <= 0:
        return None
    ratio = by_name["DL"]["vs_oracle"]
    met = bool(ratio <= DL_TARGET_FACTOR)
    return {"dl_vs_oracle": ratio, "factor": DL_TARGET_FACTOR, "met": met,
            "text": (f"DL position RMS = {ratio:.2f} × the oracle's (target ≤ {DL_TARGET_FACTOR:g}×: "
                     f"{'met' if met else 'NOT met'})")}


def _caption(reference, settings, n_steps, n_candidates) -> str:
    return (f"Closed-loop tracking of the {reference.name} path ({reference.length_mm:.0f} mm, {n_steps} steps, "
            f"waypoint spacing {_spacing(reference):.3g} mm): sampling MPC over {n_candidates} candidate inputs in "
            f"[{settings.input_low_mm:g}, {settings.input_high_mm:g}] mm², horizon {settings.horizon} (beam {settings.beam}), heading weight "
            f"{settings.heading_weight_mm:g} mm/rad; errors in mm and degrees against the time-indexed waypoints")


def _spacing(reference) -> float:
    return float(np.linalg.norm(np.diff(reference.waypoints, axis=0), axis=1).mean())


def _write_reference(reference, path):
    from tiruntime.atomic import atomic_write

    lines = ["step,y1_mm,y2_mm,heading_deg"]
    lines += [f"{k},{w[0]!r},{w[1]!r},{h!r}" for k, (w, h) in
              enumerate(zip(reference.waypoints.tolist(), reference.headings_deg.tolist()))]
    atomic_write(path, "\n".join(lines) + "\n")
