"""``softsim control``: track a path closed loop with the learned model, against an oracle.

    softsim control --model model.npz --path circle --radius 100 --train out/data/train --out ctl/

At every gait step the planner predicts, with the model, the next state for each candidate
input (a grid of the allowed box plus seeded samples), picks the one that best reaches the
next waypoints (sampling MPC, horizon ``--horizon``), applies it to the simulated robot,
measures the state and replans. The same is done with each ``--baselines`` model (fitted on
``--train``) and with an oracle whose predictions are the simulator's own. Paths: ``circle``
(``--radius``, ``--centre``, ``--turns``), ``line`` (``--length``, ``--direction``) or a CSV of
points with columns ``y1_mm,y2_mm``; waypoints every ``--spacing`` mm, one per step. Writes
``control.md``/``.csv``/``.json``, ``path.png``, ``reference.csv`` and the executed
trajectories ``trajectories/*.csv`` (as it goes). A rerun into the same folder with the same
model, training data and settings resumes: it keeps the oracle's simulated steps
(``oracle_table.npz``) and every planner that finished, and runs only the rest.
"""
from __future__ import annotations

import math

from ...arguments import MAX_SEED, MAX_STEPS, check_output_dir, int_in, positive_float
from ..experiment.robots import ROBOT_FACTORIES

#: The analytic paths; anything else given to ``--path`` is a points file.
PATH_KINDS = ("circle", "line")


def _finite_float(text):
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    return value


def _non_negative_float(text):
    import argparse

    value = _finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def register(subparsers):
    p = subparsers.add_parser("control", help="closed-loop path tracking with the learned model (vs an oracle)",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--model", required=True, metavar="MODEL.npz", help="a DL model written by softsim train")
    p.add_argument("--path", required=True, metavar="circle|line|POINTS.csv", help="the path to track")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    g = p.add_argument_group("path")
    g.add_argument("--radius", type=positive_float, default=100.0, help="circle radius, mm (default 100)")
    g.add_argument("--centre", default=None, metavar="Y1,Y2", help="circle centre, mm (default 0,RADIUS: starts at the origin)")
    g.add_argument("--turns", type=positive_float, default=1.0, help="circle: full turns (default 1)")
    g.add_argument("--length", type=positive_float, default=200.0, help="line length, mm (default 200)")
    g.add_argument("--direction", type=_finite_float, default=0.0, help="line direction, deg (default 0)")
    g.add_argument("--spacing", type=positive_float, default=10.0, help="waypoint spacing = step length, mm (default 10)")
    g.add_argument("--steps", type=int_in(1, MAX_STEPS), default=None, help="steps per planner (default: the path's)")
    m = p.add_argument_group("planner")
    m.add_argument("--grid", type=int_in(0, 101), default=11, help="candidate grid per cable (default 11; 0: none)")
    m.add_argument("--samples", type=int_in(0, 100_000), default=80, help="random candidate inputs (default 80)")
    m.add_argument("--seed", type=int_in(0, MAX_SEED), default=0, help="seed of the random candidates (default 0)")
    m.add_argument("--horizon", type=int_in(1, 5), default=2, help="steps scored ahead (default 2)")
    m.add_argument("--beam", type=int_in(0, 100_000), default=24,
                   help="first inputs continued over the horizon (default 24; 0: all)")
    m.add_argument("--heading-weight", type=_non_negative_float, default=10.0, metavar="MM_PER_RAD",
                   help="mm of position error worth one radian of heading error (default 10)")
    r = p.add_argument_group("robot and baselines")
    r.add_argument("--robot", default=None, choices=tuple(ROBOT_FACTORIES), help="override [robot] factory")
    r.add_argument("--config", default="quick", help="preset or TOML whose [robot] table is the robot (default quick)")
    r.add_argument("--train", nargs="+", default=None, metavar="FILE_OR_DIR",
                   help="training trajectories: fit the baselines on them")
    from learning.data import VIEWS

    r.add_argument("--view", default=None, choices=VIEWS,
                   help="of --train files collected through a measurement model: the measured record or the "
                        "simulator's truth (default: the view the model was trained on, which softsim train and "
                        "softsim experiment record in the model file -- truth for an experiment's model.npz, "
                        "measured for its model_realistic.npz; measured for a model that records none)")
    r.add_argument("--baselines", default=None, metavar="NAMES",
                   help="comma-separated baselines to plan with too (default gpr with --train; 'none')")
    r.add_argument("--no-oracle", action="store_true", help="skip the simulator-planned oracle")
    p.set_defaults(func=run)


def run(args) -> int:
    import json

    from learning.names import BASELINE_NAMES

    from ...errors import ConfigError
    from .evaluate import load_model_file

    out = check_output_dir(args.out)
    reference = build_reference(args)
    if args.grid == 1:
        raise ConfigError("--grid must be 0 (no grid) or at least 2 (the box's corners), got 1")
    if args.grid == 0 and args.samples == 0:
        raise ConfigError("--grid 0 and --samples 0 leave the planner no candidate inputs")
    baselines = []
    if args.baselines is not None and args.baselines.strip() != "none":
        baselines = [b.strip() for b in args.baselines.split(",") if b.strip()]
    elif args.baselines is None and args.train:
        baselines = ["gpr"]
    unknown = [b for b in baselines if b not in BASELINE_NAMES]
    if unknown:
        raise ConfigError(f"unknown baselines {unknown}; valid baselines: {', '.join(BASELINE_NAMES)}")
    if baselines and not args.train:
        raise ConfigError(f"--baselines {','.join(baselines)} needs --train (the trajectories to fit them on)")
    model = load_model_file(args.model)
    from ..experiment.config import load_config
    from ..experiment.datasets import read_named
    from ..experiment.plan import robot_settings
    from ..experiment.train import trained_view

    config = load_config(args.config)
    if args.robot:
        config = config.with_robot(args.robot)
    view = args.view or trained_view(model) or "measured"
    train = read_named(args.train, view) if args.train else {}
    low, high = _input_box(model, config)

    from ..control.models import baseline_step_models, dl_step_model
    from ..control.plant import RobotPlant
    from ..control.run import PlannerSettings, run_control

    settings = PlannerSettings(input_low_mm=low, input_high_mm=high, grid=args.grid, samples=args.samples,
                               seed=args.seed, horizon=args.horizon, heading_weight_mm=args.heading_weight,
                               beam=args.beam)
    from ..experiment.evaluate import fit_baselines
    from ..experiment.robots import make_robot

    plant = RobotPlant(robot_settings(config), make_robot)
    step_models = {"DL": dl_step_model(model)}
    fit_wall = {}
    if baselines:
        fitted, fit_wall = baseline_step_models(model, train, baselines, fit_baselines,
                                                 config.evaluation.gpr_max_samples)
        step_models.update(fitted)
    record = {"model": str(args.model), "robot": robot_settings(config), "train": list(train), "train_view": view,
              "baseline_fit_wall_s": fit_wall}
    identity = run_identity(args.model, train, view, baselines, config.evaluation.gpr_max_samples)
    summary = run_control(reference, step_models, plant, out, settings, n_steps=args.steps,
                          oracle=not args.no_oracle, record=record, dpi=config.figures.dpi, resume=True,
                          identity=identity)
    print((out / "control.md").read_text(), end="")
    print(json.dumps({"out": str(out), "target": summary["target"]}))
    return 0


def run_identity(model_path, train: dict, view: str, baselines, gpr_max_samples: int) -> str:
    """What identifies a run's step models beyond their names (the ``identity`` of
    :func:`softsim.apps.control.run.run_control`, part of the fingerprint a rerun resumes on): the
    model file's arrays and, with baselines, the training trajectories they are fitted on (their
    names, view and values) and the GPR subset size."""
    import hashlib

    import numpy as np

    from ..experiment.control_stage import model_hash

    h = hashlib.sha256()
    for name, traj in train.items():
        h.update(name.encode())
        h.update(np.ascontiguousarray(traj.inputs, dtype=float).tobytes())
        h.update(np.ascontiguousarray(traj.states, dtype=float).tobytes())
    fit = {"trajectories": h.hexdigest(), "view": view, "gpr_max_samples": int(gpr_max_samples)} if baselines else None
    return str({"model": model_hash(model_path), "baselines_fit": fit})


def build_reference(args):
    """The reference path of the command line (a points file is read and checked here)."""
    from learning.planning import circle_path, line_path, polyline_path, read_points_csv

    from ...errors import ConfigError

    try:
        if args.path == "circle":
            centre = None if args.centre is None else _pair(args.centre, "--centre")
            return circle_path(args.radius, centre, args.spacing, args.turns)
        if args.path == "line":
            return line_path(args.length, args.direction, args.spacing)
    except ValueError as exc:  # too long a path: its length, waypoints and the limit
        if isinstance(exc, ConfigError):
            raise
        options = "--radius/--turns" if args.path == "circle" else "--length"
        raise ConfigError(f"--path {args.path}: {exc} ({options}, --spacing)") from None
    from pathlib import Path

    if not Path(args.path).is_file():
        raise ConfigError(f"--path {args.path}: neither {' nor '.join(PATH_KINDS)} nor a points file")
    points = read_points_csv(args.path)
    try:
        return polyline_path(points, args.spacing, name=Path(args.path).stem)
    except ValueError as exc:
        raise ConfigError(f"--path {args.path}: {exc} (--spacing)") from None


def _pair(text, option):
    from ...errors import ConfigError

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{option} must be Y1,Y2 in mm (two finite numbers), got {text!r}")
    return values


def _input_box(model, config):
    """The allowed pulls (mm): the range the model was trained on (its input normaliser), else the config's."""
    norm = model.input_normalizer
    if norm is not None and norm.low is not None and norm.low.size >= 2:
        return float(norm.low[0]), float(norm.high[0])
    return float(config.collection.input_low_mm), float(config.collection.input_high_mm)
