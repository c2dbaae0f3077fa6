"""``[comparison]``: the same experiment, small, on a second robot, reported side by side.

The presets run the robot on its floor (``inchworm-floor``); the comparison runs a small
collection of the robot without a floor (``inchworm``, what earlier versions learned) so that the
report shows what the floor changes, in two tables:

- **per-step motion**: one gait step from rest at a few fixed pulls (:data:`MOTION_PULLS`) on
  each robot: stride Δy1, drift Δy2, turn Δθ, the cable tensions, the lowest point of the body
  during the pull (below 0: under the floor the robot should stand on) and the step's wall time;
- **Table I**: DL and the baselines trained and tested on the comparison robot's own small
  collection, beside the main run's (the comparison's trajectories are the main plan's first
  ones, with the same names and seeds, and shorter).

The comparison is a complete run of :func:`~softsim.apps.experiment.pipeline.run_experiment` in
``OUT/comparison/`` (its own ``config.toml``, ``data/``, ``report.md``; it resumes as any run
does) with figures, control, the convergence study, the improved DL and the measurement model
switched off; the per-step motion goes to ``OUT/comparison/motion.json``.
"""
from __future__ import annotations

import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ...io.atomic import atomic_write

#: The pulls (l1, l2) in mm of the per-step motion table: straight, a turn each way, a large
#: asymmetric pull and the largest straight one.
MOTION_PULLS = ((10.0, 10.0), (18.0, 27.0), (27.0, 18.0), (25.0, 5.0), (30.0, 30.0))


def comparison_config(config):
    """The configuration of the comparison run: the main one with ``[comparison]``'s robot and sizes."""
    cm = config.comparison
    robot = {"factory": cm.factory, "params": dict(cm.params)}
    return config.replace(
        experiment={"name": f"{config.experiment.name}-comparison"},
        robot=robot,
        collection={"train_random": cm.train_random, "train_map_tracking": 0, "train_steps": cm.train_steps,
                    "test_steps": list(cm.test_steps)},
        learning={"improved": False, "convergence": False},
        measurement={"enabled": False},
        figures={"enabled": False},
        control={"enabled": False},
        comparison={"enabled": False})


def step_motion(robot_settings: dict, pulls=MOTION_PULLS) -> list:
    """One gait step from rest at each pull on the robot of ``robot_settings`` (in this process).

    Returns
    -------
    list of dict
        ``l1_mm, l2_mm, dy1_mm, dy2_mm, dtheta_deg, tensions_N, lowest_point_mm, wall_s`` per pull
        (``tensions_N`` and ``lowest_point_mm`` ``None`` where the robot does not report them).
    """
    import time

    from ..robot import MmDegRobot
    from .robots import make_robot

    robot = MmDegRobot(make_robot(robot_settings))
    rows = []
    for l1, l2 in pulls:
        before = robot.reset(0.0, 0.0, 0.0)
        t0 = time.perf_counter()
        result = robot.robot.step(l1 * 1e-3, l2 * 1e-3)
        wall = time.perf_counter() - t0
        after = robot.state()
        info = getattr(result, "info", {}) or {}
        tensions = info.get("tensions")
        rows.append({"l1_mm": l1, "l2_mm": l2, "dy1_mm": float(after[0] - before[0]),
                     "dy2_mm": float(after[1] - before[1]), "dtheta_deg": float(after[2] - before[2]),
                     "tensions_N": [float(t) for t in tensions] if tensions is not None else None,
                     "lowest_point_mm": info.get("lowest_point_mm"), "wall_s": wall})
    return rows


def motion_side_by_side(main_robot: dict, other_robot: dict, path: Path, pulls=MOTION_PULLS) -> dict:
    """:func:`step_motion` of both robots, each in its own spawned worker process, written to
    ``path`` (JSON) and returned; an existing file for the same robots and pulls is reused."""
    key = {"main": main_robot, "comparison": other_robot, "pulls": [list(p) for p in pulls]}
    if path.exists():
        saved = json.loads(path.read_text())
        if saved.get("key") == json.loads(json.dumps(key)):
            return saved
    context = multiprocessing.get_context("spawn")   # Taichi never runs in the stage's process
    with ProcessPoolExecutor(max_workers=2, mp_context=context) as pool:
        main_rows, other_rows = pool.submit(step_motion, main_robot, pulls), pool.submit(step_motion, other_robot, pulls)
        result = {"key": key, "main": main_rows.result(), "comparison": other_rows.result()}
    atomic_write(path, json.dumps(result, indent=2) + "\n")
    return result


def run_comparison(config, out_dir, run_experiment, progress: bool, log=print) -> dict:
    """Run the comparison of ``config`` into ``OUT/comparison`` with ``run_experiment`` (the
    pipeline's, passed in: this module does not import the pipeline that imports it); returns what
    the report shows: ``robot`` (the comparison's ``[robot]`` table), ``table1`` (its clean
    Table I), ``trajectories`` (names and steps) and ``motion`` (:func:`motion_side_by_side`)."""
    from .plan import robot_settings

    sub = comparison_config(config)
    folder = Path(out_dir) / "comparison"
    summary = run_experiment(sub, folder, progress=progress, log=lambda line: log(f"  comparison {line}"))
    motion = motion_side_by_side(robot_settings(config), robot_settings(sub), folder / "motion.json")
    return {"robot": summary["robot"], "robot_model": summary["robot_model"], "table1": summary["table1"],
            "table1_physical": summary["table1_physical"],
            "trajectories": [{"name": t["name"], "role": t["role"], "steps": t["steps"]} for t in summary["trajectories"]],
            "motion": motion, "wall_s": sum(summary["wall_s"].values())}
