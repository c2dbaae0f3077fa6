"""Coverage curves: how fast an input policy excites the RBF lattice (paper VI-A, Figs 4-5).

The coverage after k steps is the fraction of the lattice's nodes whose maximum activation
along the first k inputs Z = (l1, l2, theta) is at least the threshold
(:func:`learning.excitation.coverage`), on the whole lattice and on its theta = 0 plane.

* :func:`coverage_curve` -- the curve of one recorded trajectory (incremental: one sparse
  evaluation of the whole trajectory, then running maxima per node);
* :func:`drive` -- run a policy on a robot in memory (no files; the fake robot makes a
  3000-step trajectory take seconds), for studies over many seeds;
* :func:`coverage_study` -- curves of several policies over several seeds, with mean and spread;
* :func:`recorded_coverage_study` -- the same with each trajectory written by the resumable
  collector (:func:`softsim.apps.experiment.collect.collect_trajectory`), for the FEM robot: a
  killed study run again continues from the last checkpoint of each trajectory, and finished
  trajectories are read back, not re-simulated.
"""
from __future__ import annotations

import numpy as np

from ..robot import MmDegRobot


def coverage_curve(trajectory, lattice, normalizer, threshold: float, checkpoints, cutoff: float = 4.0) -> dict:
    """Coverage of ``lattice`` after each number of steps in ``checkpoints``.

    Parameters
    ----------
    trajectory : learning.data.Trajectory
    lattice : learning.rbf.RBFLattice
    normalizer : learning.normalization.Normalizer
        Physical Z (l1 mm, l2 mm, theta deg) -> lattice units.
    threshold : float
        Activation at which a node counts as excited.
    checkpoints : sequence of int
        Step counts (clipped to the trajectory's length).

    Returns
    -------
    dict
        ``steps`` (list of int), ``slice`` and ``whole`` (fractions, one per checkpoint).
    """
    Z, _ = trajectory.pairs()
    Zn = normalizer.transform(Z)
    indptr, indices, values = lattice.sparse_csr(Zn, cutoff)
    rows = np.repeat(np.arange(Zn.shape[0]), np.diff(indptr))
    # the first step at which each (node) activation reaches the threshold
    hit = values >= threshold
    first = np.full(lattice.n_nodes, np.iinfo(np.int64).max)
    np.minimum.at(first, indices[hit].astype(np.int64), rows[hit])
    plane = lattice.slice_nodes(axis=2, value=0.0)
    steps = [int(min(max(int(c), 0), Zn.shape[0])) for c in checkpoints]
    return {"steps": steps,
            "slice": [float(np.mean(first[plane] < k)) for k in steps],
            "whole": [float(np.mean(first < k)) for k in steps]}


def drive(robot, policy, steps: int, start_pose=(0.0, 0.0, 0.0), low_mm: float = 0.0, high_mm: float = 30.0):
    """Run ``policy`` on ``robot`` (a :class:`softsim.apps.robot.Robot`) for ``steps`` gait steps
    in memory; a Trajectory (mm, deg).

    The same loop as the collector's (row k: state at the start of step k, input during it) without
    files, checkpoints or measurement model, through the same mm/deg adapter
    (:class:`softsim.apps.robot.MmDegRobot`).
    """
    from learning.data import Trajectory

    robot = MmDegRobot(robot)
    inputs, states = np.zeros((steps, 2)), np.zeros((steps + 1, 3))
    states[0] = robot.reset(*start_pose)
    for k in range(steps):
        l1, l2 = policy(states[k].copy(), Trajectory(inputs[:k], states[:k + 1]))
        inputs[k] = np.clip((l1, l2), low_mm, high_mm)
        states[k + 1] = robot.step(inputs[k, 0], inputs[k, 1])
    return Trajectory(inputs, states, {"policy": getattr(policy, "name", "?")})


def coverage_study(policies: dict, seeds, steps: int, robot_settings: dict, lattice, threshold: float,
                   checkpoints=None, low_mm: float = 0.0, high_mm: float = 30.0) -> dict:
    """Coverage curves of several policies over several seeds.

    Parameters
    ----------
    policies : dict label -> callable(seed) returning a policy
    seeds : sequence of int
    steps : int
    robot_settings : dict
        ``[robot]`` settings (:func:`softsim.apps.experiment.robots.make_robot`).
    lattice : learning.rbf.RBFLattice
        The lattice whose coverage is measured (the paper's 17^3).
    threshold : float
    checkpoints : sequence of int, optional
        Default: 20 points from 0 to ``steps``.

    Returns
    -------
    dict label -> ``{"steps", "slice": (n_seeds, n_checkpoints) list, "whole": ..., "slice_mean",
    "slice_min", "slice_max", "whole_mean"}``.
    """
    from learning.normalization import paper_input_normalizer

    from .robots import make_robot

    checkpoints = list(checkpoints) if checkpoints is not None else [int(s) for s in np.linspace(0, steps, 21)]
    normalizer = paper_input_normalizer(low_mm, high_mm)
    out = {}
    for label, factory in policies.items():
        curves = []
        for seed in seeds:
            traj = drive(make_robot(robot_settings), factory(seed), steps, low_mm=low_mm, high_mm=high_mm)
            curves.append(coverage_curve(traj, lattice, normalizer, threshold, checkpoints))
        sl = np.array([c["slice"] for c in curves])
        wh = np.array([c["whole"] for c in curves])
        out[label] = {"steps": checkpoints, "seeds": list(seeds), "slice": sl.tolist(), "whole": wh.tolist(),
                      "slice_mean": sl.mean(0).tolist(), "slice_min": sl.min(0).tolist(),
                      "slice_max": sl.max(0).tolist(), "whole_mean": wh.mean(0).tolist()}
    return out


def _summarise(curves: list, checkpoints) -> dict:
    sl = np.array([c["slice"] for c in curves])
    wh = np.array([c["whole"] for c in curves])
    return {"steps": list(checkpoints), "slice": sl.tolist(), "whole": wh.tolist(),
            "slice_mean": sl.mean(0).tolist(), "slice_min": sl.min(0).tolist(),
            "slice_max": sl.max(0).tolist(), "whole_mean": wh.mean(0).tolist()}


def recorded_coverage_study(policies: dict, seeds, steps: int, robot_settings: dict, lattice, threshold: float,
                            trajectory_dir, checkpoints=None, low_mm: float = 0.0, high_mm: float = 30.0,
                            chunk_steps: int = 25, on_failure: str = "truncate", progress: bool = True,
                            order: str = "seed") -> dict:
    """Coverage curves of several policies over several seeds, every trajectory collected to files.

    Each (policy, seed) trajectory is a :class:`~softsim.apps.experiment.collect.TrajectorySpec`
    named ``{policy}_seed{seed}_{steps}`` collected into ``trajectory_dir`` without measurement
    model (coverage is a property of the inputs the robot really received and the headings it
    really had): an interrupted study run again resumes each trajectory from its last checkpoint
    and reads finished ones back. The curves are those of :func:`coverage_curve`.

    Parameters
    ----------
    policies : dict label -> (policy name, policy options)
        Policy names of :data:`softsim.apps.experiment.policies.POLICIES` (``"random"``,
        ``"map-tracking"``) and the spec's ``policy_options``.
    seeds : sequence of int
    steps : int
    robot_settings : dict
        ``[robot]`` settings.
    lattice : learning.rbf.RBFLattice
    threshold : float
    trajectory_dir : path-like
    checkpoints : sequence of int, optional
        Default: 20 points from 0 to ``steps``.
    chunk_steps : int
        Steps between checkpoints of the collector (what a kill can lose).
    on_failure : {"truncate", "error"}
        A failing gait step ends that trajectory (its curve is flat from there; the sidecar
        records where) or stops the study.
    order : {"seed", "policy"}
        ``"seed"`` runs every policy's seed 1 before any seed 2, so a study stopped early has
        comparable curves.

    Returns
    -------
    dict label -> the entries of :func:`coverage_study`, plus ``"stopped_early"`` (one entry per
    seed: None or the collector's record).
    """
    from learning.data import read_trajectory
    from learning.normalization import paper_input_normalizer

    from .collect import TrajectorySpec, collect_trajectory

    if order not in ("seed", "policy"):
        raise ValueError(f"order must be 'seed' or 'policy', got {order!r}")
    checkpoints = list(checkpoints) if checkpoints is not None else [int(s) for s in np.linspace(0, steps, 21)]
    normalizer = paper_input_normalizer(low_mm, high_mm)
    seeds = list(seeds)
    jobs = [(label, seed) for seed in seeds for label in policies] if order == "seed" else \
        [(label, seed) for label in policies for seed in seeds]
    results = {}
    for label, seed in jobs:
        name, options = policies[label]
        spec = TrajectorySpec(name=f"{name}_seed{seed}_{steps}", policy=name, steps=steps, seed=seed,
                              input_low_mm=low_mm, input_high_mm=high_mm, robot=dict(robot_settings),
                              policy_options=dict(options), chunk_steps=chunk_steps, on_failure=on_failure)
        if options:
            spec = TrajectorySpec(**{**spec.__dict__, "name": f"{name}_{spec.fingerprint()[:8]}_seed{seed}_{steps}"})
        res = collect_trajectory(spec, trajectory_dir, progress=progress)
        traj = read_trajectory(res.csv_path)
        results[label, seed] = (coverage_curve(traj, lattice, normalizer, threshold, checkpoints),
                                res.stopped_early)
    out = {}
    for label in policies:
        curves = [results[label, s][0] for s in seeds]
        out[label] = {**_summarise(curves, checkpoints), "seeds": seeds,
                      "stopped_early": [results[label, s][1] for s in seeds]}
    return out


def main(argv=None) -> int:
    """``python -m softsim.apps.experiment.coverage``: random vs map-tracking over seeds (JSON + figure)."""
    import argparse
    import json
    from pathlib import Path

    from learning.policy import POLICIES, MapTrackingPolicy, make_policy
    from learning.rbf import RBFLattice

    from .figures import plot_coverage_curves

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--robot", default="fake", help="[robot] factory (default fake: seconds per trajectory; "
                    "inchworm: the FEM robot, about 0.2-1 s per gait step)")
    ap.add_argument("--params", default="{}", help="[robot] params as JSON, e.g. '{\"turn_gain\": 3}'")
    ap.add_argument("--target-tets", type=int, default=None, help="inchworm mesh size (default: the robot's, 3000)")
    ap.add_argument("--seeds", type=int, default=4, help="seeds 1..N per policy")
    ap.add_argument("--steps", type=int, default=3000, help="steps per trajectory (the paper: 3000)")
    ap.add_argument("--threshold", type=float, default=0.5, help="activation at which a node is excited")
    ap.add_argument("--lookahead", type=float, nargs="*", default=[], help="also map-tracking with these look-aheads")
    ap.add_argument("--record", choices=("auto", "yes", "no"), default="auto",
                    help="collect each trajectory to OUT/trajectories with the resumable collector (a re-run "
                    "resumes); auto: yes for every robot but the fake one")
    ap.add_argument("--checkpoint-steps", type=int, default=25, help="steps between the collector's checkpoints")
    ap.add_argument("--out", required=True, help="output folder")
    args = ap.parse_args(argv)
    robot = {"factory": args.robot, "params": json.loads(args.params)}
    if args.target_tets is not None:
        robot["target_tets"] = args.target_tets
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = range(1, args.seeds + 1)
    record = args.record == "yes" or (args.record == "auto" and args.robot != "fake")
    if record:
        specs = {name.replace("_", "-"): (name.replace("_", "-"), {}) for name in POLICIES}
        for la in args.lookahead:
            specs[f"map-tracking, look-ahead {la:g}"] = ("map-tracking", {"lookahead": la})
        study = recorded_coverage_study(specs, seeds, args.steps, robot, RBFLattice(), args.threshold,
                                        out / "trajectories", chunk_steps=args.checkpoint_steps)
    else:
        policies = {name.replace("_", "-"): (lambda n: lambda s: make_policy(n, seed=s))(name) for name in POLICIES}
        for la in args.lookahead:
            policies[f"map-tracking, look-ahead {la:g}"] = (lambda la: lambda s: MapTrackingPolicy(seed=s, lookahead=la))(la)
        study = coverage_study(policies, seeds, args.steps, robot, RBFLattice(), args.threshold)
    for label, c in study.items():
        c["policy"] = "random" if label == "random" else "map-tracking"
    (out / "coverage_study.json").write_text(json.dumps({"robot": robot, "threshold": args.threshold, **study}, indent=1))
    plot_coverage_curves(study, args.threshold, out / "coverage_study.png",
                         f"{args.robot} robot, {args.seeds} seeds, paper lattice 17^3, k ≥ {args.threshold:g}")
    for label, c in study.items():
        print(f"{label}: θ = 0 coverage at {args.steps} steps {100 * c['slice_mean'][-1]:.1f}% "
              f"(min {100 * c['slice_min'][-1]:.1f}%, max {100 * c['slice_max'][-1]:.1f}%); whole lattice "
              f"{100 * c['whole_mean'][-1]:.1f}%")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
