"""The experiment's control stage: closed-loop path tracking with the learned models (``[control]``).

After the evaluation, the simulated robot tracks the ``[control]`` reference path closed loop
(:func:`softsim.apps.control.run.run_control`, the run of ``softsim control``), planned by
sampling MPC with

* ``DL`` -- the faithful DL model of the clean regime (``OUT/model.npz``),
* ``DL_rls`` -- the improved DL (``OUT/model_rls.npz``; with ``[control] improved``),
* the best baseline -- ``[control] baseline = "best"``: of the paper's five baselines, the one
  with the lowest geometric-mean error E over the rows of the clean Table I, refitted on the
  clean training trajectories exactly as the evaluation fits it (or a named baseline),
* ``oracle`` -- the simulator itself (one simulated step per candidate input).

All planners choose among the same candidate inputs, so they differ only in their predictions.
The clean regime is the one controlled: the plant is the simulator without measurement model.
The stage runs in one worker process (Taichi never runs in the experiment's own process; the
analytic fake robot runs in it) and writes ``OUT/control/`` (``control.md``/``.csv``/``.json``, ``path.png``, ``reference.csv``,
``trajectories/``, ``oracle_table.npz``). It resumes: a re-run keeps the oracle's simulated steps
and every planner that finished (the fingerprint includes a hash of the models' arrays, so a model
that changed runs again).
"""
from __future__ import annotations

import hashlib
import math
import sys
import time
from pathlib import Path

from .table import PAPER_BASELINES

#: Folder of the control stage's outputs inside the experiment's output folder.
CONTROL_DIR = "control"


def choose_baseline(config, table1) -> dict | None:
    """The baseline that plans in the control stage, and why.

    Parameters
    ----------
    config : ExperimentConfig
    table1 : list of dict
        The clean Table I rows (``trajectory``, ``state`` and one error per model).

    Returns
    -------
    dict or None
        ``{"name", "why", "geometric_mean_E"}`` (per candidate baseline), or None with
        ``[control] baseline = ""`` or no paper baseline in the table.
    """
    wanted = config.control.baseline
    if wanted == "":
        return None
    names = [b for b in PAPER_BASELINES if b in config.evaluation.baselines]
    scores = {}
    for name in names:
        values = [float(r[name]) for r in table1 if r.get(name) is not None and math.isfinite(float(r[name]))]
        if values and min(values) > 0:
            scores[name] = math.exp(sum(math.log(v) for v in values) / len(values))
    if wanted != "best":
        return {"name": wanted, "why": "named in [control] baseline", "geometric_mean_E": scores}
    if not scores:
        return None
    best = min(scores, key=scores.get)
    return {"name": best, "why": "the paper's baseline with the lowest geometric-mean E over the clean Table I",
            "geometric_mean_E": scores}


def reference_path(control):
    """The reference path of a ``[control]`` section (:class:`learning.planning.ReferencePath`)."""
    from learning.planning import circle_path, line_path, polyline_path, read_points_csv

    if control.path == "circle":
        return circle_path(control.radius_mm, None, control.spacing_mm, control.turns)
    if control.path == "line":
        return line_path(control.length_mm, control.direction_deg, control.spacing_mm)
    return polyline_path(read_points_csv(control.path), control.spacing_mm, name=Path(control.path).stem)


def planner_settings(config):
    """The :class:`softsim.apps.control.run.PlannerSettings` of ``[control]`` (input box of ``[collection]``)."""
    from ..control.run import PlannerSettings

    co, c = config.control, config.collection
    return PlannerSettings(input_low_mm=c.input_low_mm, input_high_mm=c.input_high_mm, grid=co.grid,
                           samples=co.samples, seed=co.seed, horizon=co.horizon,
                           heading_weight_mm=co.heading_weight_mm, beam=co.beam)


def model_files(config, out_dir) -> dict:
    """The DL model files that plan: planner name -> path (those that exist)."""
    out = Path(out_dir)
    files = {"DL": out / "model.npz"}
    if config.control.improved and config.learning.improved:
        files["DL_rls"] = out / "model_rls.npz"
    return {name: path for name, path in files.items() if path.is_file()}


def run_control_stage(config, out_dir, table1, log=print, progress: bool = True) -> dict:
    """Run the control stage of ``config`` for the experiment in ``out_dir`` (and wait for it).

    Parameters
    ----------
    config : ExperimentConfig
    out_dir : path-like
        The experiment's output folder (holding the trained models and ``data/train``).
    table1 : list of dict
        The clean Table I (to choose the best baseline).
    log : callable
        Receives the stage's result lines (the DL models' ratios to the oracle).
    progress : bool
        Progress lines from the worker (oracle candidates simulated, steps per planner) on stderr.

    Returns
    -------
    dict
        ``rows`` (the control table), ``target`` (DL vs oracle), ``checks`` (one per DL model:
        position RMS / the oracle's, against ``[control] dl_factor``), ``baseline`` (the choice),
        ``figure``, ``folder``, ``resumed`` (planners kept from a previous run), ``oracle``
        (its cost and whether it was exact), ``wall_s`` (the worker's time), ``caption``.
    """
    return start_control_stage(config, out_dir, table1, progress).result(log)


def start_control_stage(config, out_dir, table1, progress: bool = True) -> "ControlStage":
    """Start the control stage in a worker process and return at once (see :class:`ControlStage`).

    The experiment starts it after the evaluation and collects it after the convergence study,
    which runs in this process meanwhile: on two cores the stage then adds little wall time. The
    fake robot runs here and now (no Taichi, no threads; a spawn would cost more than the stage).
    """
    from .config import dump_toml

    out = Path(out_dir)
    baseline = choose_baseline(config, table1)
    files = model_files(config, out)
    task = (dump_toml(config), str(out), {k: str(v) for k, v in files.items()},
            None if baseline is None else baseline["name"], progress)
    return ControlStage(config, out, baseline, task, in_process=config.robot.factory == "fake")


class ControlStage:
    """A control stage under way: :meth:`result` waits for it and returns its summary."""

    def __init__(self, config, out: Path, baseline, task, in_process: bool):
        self.config, self.out, self.baseline = config, out, baseline
        self._executor = self._future = self._summary = None
        if in_process:
            self._summary = _control_task(*task)
        else:
            from .executors import make_executor

            self._executor = make_executor(workers=1)
            try:
                self._future = self._executor.submit(_control_task, *task, True)
            except BaseException:
                self._executor.shutdown(wait=False, cancel_futures=True)
                raise

    def result(self, log=print) -> dict:
        """Wait for the stage; its summary (see :func:`run_control_stage`)."""
        if self._summary is None:
            try:
                self._summary = self._future.result()
            finally:
                self._executor.shutdown()
        summary, out = self._summary, self.out
        checks = control_checks(summary["rows"], self.config.control.dl_factor)
        for check in checks.values():
            log(f"[control] {check['text']}")
        return {"rows": summary["rows"], "target": summary.get("target"), "checks": checks, "baseline": self.baseline,
                "figure": summary.get("figure"), "folder": str(out / CONTROL_DIR), "resumed": summary.get("resumed", []),
                "oracle": summary.get("oracle"), "failures": {n: r["failure"] for n, r in summary["runs"].items()
                                                              if "failure" in r},
                "steps": summary["steps"], "candidates": summary["candidates"], "reference": summary["reference"],
                "caption": summary.get("caption", ""), "wall_s": summary["worker_wall_s"],
                "setup_s": summary.get("setup_s"),
                "planner_wall_s": {n: r.get("wall_s") for n, r in summary["runs"].items()}}

    def cancel(self) -> None:
        """Stop waiting (an error elsewhere): the worker is shut down; what it finished is on disk."""
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)


def control_checks(rows, factor: float) -> dict:
    """Per DL model: its position RMS error over the oracle's, passed when at most ``factor``.

    A DL model whose run failed (no row) fails its check.
    """
    from ..control.report import ORACLE

    by_name = {r["planner"]: r for r in rows}
    oracle = by_name.get(ORACLE)
    checks = {}
    for name, who in (("DL", "faithful DL"), ("DL_rls", "improved DL")):
        row = by_name.get(name)
        if oracle is None or not oracle["position_rms_mm"] > 0:
            continue
        key = "control_dl" if name == "DL" else "control_dl_rls"
        if row is None:
            continue
        ratio = row["position_rms_mm"] / oracle["position_rms_mm"]
        checks[key] = {"passed": bool(ratio <= factor), "factor": factor, "ratio": ratio,
                       "text": f"closed loop: the {who}-planned path's position RMS error = {ratio:.3g}x the oracle's "
                               f"({row['position_rms_mm']:.3g} mm vs {oracle['position_rms_mm']:.3g} mm; heading "
                               f"{row['heading_rms_deg']:.3g}° vs {oracle['heading_rms_deg']:.3g}°; limit {factor:g}x)"}
    return checks


def model_hash(path) -> str:
    """SHA-256 of a model file's arrays (names, dtypes, shapes, values): not of its zip bytes, which
    carry write times."""
    import numpy as np

    h = hashlib.sha256()
    with np.load(path, allow_pickle=False) as f:
        for key in sorted(f.files):
            a = np.ascontiguousarray(f[key])
            h.update(f"{key}:{a.dtype.str}:{a.shape}".encode())
            h.update(a.tobytes())
    return h.hexdigest()


def _control_task(config_toml: str, out_dir: str, files: dict, baseline: str | None, progress: bool = True,
                  single_threaded: bool = False) -> dict:
    """Worker entry point: fit the baseline, build the robot, run the closed loops (resuming).

    ``single_threaded``: limit this worker to one thread (it runs beside the convergence study)."""
    t0 = time.perf_counter()
    if single_threaded:
        from .threads import limit_threads
        limit_threads()
    from learning.data import read_trajectory
    from learning.model import load_model

    from ..control.models import baseline_step_models, dl_step_model
    from ..control.plant import RobotPlant
    from ..control.run import _caption, run_control
    from .config import parse_config
    from .evaluate import fit_baselines
    from .plan import robot_settings, trajectory_plan
    from .robots import make_robot

    config = parse_config(config_toml, "control stage")
    out = Path(out_dir)

    def log(message):   # live, from the worker: the stage takes minutes on the FEM robot
        if progress:
            print(f"[control] {message}", file=sys.stderr, flush=True)

    models = {name: load_model(path) for name, path in files.items()}
    step_models = {name: dl_step_model(m) for name, m in models.items()}
    identity = {name: model_hash(path) for name, path in files.items()}
    fit_wall = {}
    if baseline is not None and "DL" in models:
        train = {s.name: read_trajectory(out / "data" / "train" / f"{s.name}.csv", view="truth")
                 for s in trajectory_plan(config)["train"]}
        fitted, fit_wall = baseline_step_models(models["DL"], train, [baseline], fit_baselines,
                                               config.evaluation.gpr_max_samples)
        step_models.update(fitted)
        identity[baseline] = f"fitted on {sorted(train)} with the DL model's normalisers"
    reference = reference_path(config.control)
    settings = planner_settings(config)
    n_steps = config.control.steps or reference.n_steps
    plant = RobotPlant(robot_settings(config), make_robot)
    record = {"models": {k: str(v) for k, v in files.items()}, "baseline": baseline,
              "baseline_fit_wall_s": fit_wall, "source": "softsim experiment, control stage"}
    setup_s = time.perf_counter() - t0
    summary = run_control(reference, step_models, plant, out / CONTROL_DIR, settings, n_steps=n_steps,
                          oracle=True, record=record, log=log, dpi=config.figures.dpi, resume=True,
                          identity=str(sorted(identity.items())))
    summary["caption"] = _caption(reference, settings, n_steps, summary["candidates"])
    summary["worker_wall_s"] = time.perf_counter() - t0
    summary["setup_s"] = setup_s   # imports, models, the baseline's fit, the robot
    return summary
