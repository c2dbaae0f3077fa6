"""Benchmark: cost of one collected gait step, and the collection stage extrapolated to scale.

Runs one random-input trajectory with the robot of a config (default: the quick preset) in this
process, single-threaded by default (as each parallel worker runs), and reports the per-step
median / mean / p90 wall time, then extrapolates the collection stage of the quick and paper
presets as ``median step time x total steps / workers`` (and with the mean step time, which
long solves of hard steps pull above the median). The robot-step time excludes the policy.

    python benchmarks/bench_collection.py               # 500 steps
    python benchmarks/bench_collection.py --quick       # 30 steps (< 1 min)
    python benchmarks/bench_collection.py --smoke       # 3 steps of the fake robot (a few seconds)

``--smoke`` proves the script and the collection machinery run: it drives the analytic ``fake``
robot (no FEM; ``bench_gait.py --smoke`` covers the inchworm) unless ``--robot`` says otherwise.
    python benchmarks/bench_collection.py --json out.json --threads 2
"""
import argparse
import os
import sys
import tempfile

from _common import add_mode_arguments, mode_of, write_json


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=None, help="steps to measure (default 500; quick 30, smoke 3)")
    add_mode_arguments(parser, quick_help="30 steps, < 1 min", smoke_help="3 steps of the fake robot, a few seconds")
    parser.add_argument("--config", default="quick", help="preset or TOML whose [robot] is measured")
    parser.add_argument("--robot", default=None, choices=("inchworm", "fake"),
                        help="robot factory (default: the config's; smoke: fake)")
    parser.add_argument("--threads", type=int, default=1, help="BLAS/MKL/Taichi threads (default 1, as a worker)")
    args = parser.parse_args(argv)
    mode = mode_of(args)
    steps = args.steps or {"smoke": 3, "quick": 30, "full": 500}[mode]
    if steps < 1 or args.threads < 1:
        parser.error(f"--steps and --threads must be at least 1, got {steps} and {args.threads}")
    if args.threads == 1:
        from softsim.apps.experiment.threads import limit_threads
        limit_threads()  # before the robot (Taichi, PARDISO) starts
    else:
        os.environ.update({k: str(args.threads) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")})

    import numpy as np

    from softsim.apps.experiment.collect import TrajectorySpec, collect_trajectory
    from softsim.apps.experiment.config import load_config
    from softsim.apps.experiment.plan import robot_settings

    config = load_config(args.config)
    robot = args.robot or ("fake" if mode == "smoke" else None)
    if robot:
        config = config.replace(robot={"factory": robot})
    spec = TrajectorySpec("bench", "random", steps, seed=0, robot=robot_settings(config),
                          input_low_mm=config.collection.input_low_mm,
                          input_high_mm=config.collection.input_high_mm, chunk_steps=50)
    with tempfile.TemporaryDirectory() as tmp:
        result = collect_trajectory(spec, tmp, progress=sys.stderr.isatty())
    t = np.asarray(result.step_times_s)
    row = {"robot": config.robot.factory, "target_tets": config.robot.target_tets, "mode": config.robot.mode,
           "threads": args.threads, "steps": steps, "wall_s": result.wall_s,
           "median_step_s": float(np.median(t)), "mean_step_s": float(t.mean()),
           "p90_step_s": float(np.percentile(t, 90)), "extrapolated": {}}
    for preset in ("quick", "paper"):
        c = load_config(preset).collection
        total = c.train_steps * (c.train_random + c.train_map_tracking) + sum(c.test_steps)
        row["extrapolated"][preset] = {"steps": total, "workers": c.workers,
                                       "collection_s": row["median_step_s"] * total / c.workers,
                                       "collection_s_from_mean": row["mean_step_s"] * total / c.workers}
    print(f"robot={row['robot']} target_tets={row['target_tets']} mode={row['mode']} threads={args.threads}")
    print(f"{'steps':>6} {'median ms':>10} {'mean ms':>9} {'p90 ms':>8} {'wall s':>8}")
    print(f"{steps:>6} {1e3 * row['median_step_s']:>10.2f} {1e3 * row['mean_step_s']:>9.2f} "
          f"{1e3 * row['p90_step_s']:>8.2f} {row['wall_s']:>8.1f}")
    print(f"\nextrapolated with this robot's median step ({row['robot']}, target_tets={row['target_tets']}):")
    print(f"{'preset':>6} {'steps':>7} {'workers':>7} {'median x steps / workers':>25} {'mean x steps / workers':>23}")
    for preset, e in row["extrapolated"].items():
        print(f"{preset:>6} {e['steps']:>7} {e['workers']:>7} {e['collection_s'] / 60:>21.1f} min "
              f"{e['collection_s_from_mean'] / 60:>19.1f} min")
    extra = {("robot_mode" if k == "mode" else k): v for k, v in row.items()}  # "mode" is the benchmark's
    write_json(args.json, "bench_collection", mode, [row], **extra)
    return 0


if __name__ == "__main__":
    sys.exit(main())
