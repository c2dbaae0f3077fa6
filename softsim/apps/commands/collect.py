"""``softsim collect``: drive the inchworm's gait with an input policy and record trajectories.

Example::

    softsim collect --policy map-tracking --steps 4000 --seed 1 --trajectories 4 --workers 2 --out data/

writes ``data/map-tracking-seed1.csv`` ... ``map-tracking-seed4.csv`` (+ ``.json`` sidecars).
Re-running the same command after an interruption resumes each unfinished trajectory; finished
ones are skipped. Robot, input-bound and measurement settings come from ``--config`` (default
``quick``): with its ``[measurement]`` model enabled the CSV holds the measured record (commanded
inputs, noisy poses) and the ground truth in extra columns; ``--clean`` collects without it.
A collection estimated to take more than a minute prints its size first; a huge one (more than
12 hours, or more than half the machine's memory) needs ``--yes``.
"""
from __future__ import annotations

import json

from ...arguments import (MAX_SEED, MAX_STEPS, MAX_TRAJECTORIES, MAX_WORKERS, check_output_dir, int_in,
                               scheduler_address)
from ..experiment.config import ON_FAILURE
from ..experiment.policies import POLICIES
from ..experiment.robots import ROBOT_FACTORIES


def register(subparsers):
    p = subparsers.add_parser("collect", help="collect gait trajectories (resumable, parallel)",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", required=True, choices=POLICIES, help="input policy")
    p.add_argument("--steps", required=True, type=int_in(1, MAX_STEPS), help="gait steps per trajectory")
    p.add_argument("--seed", type=int_in(0, MAX_SEED), default=0, help="seed of the first trajectory (default 0)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--trajectories", type=int_in(1, MAX_TRAJECTORIES), default=1, metavar="M",
                   help="number of trajectories, seeds SEED .. SEED+M-1 (default 1)")
    workers = p.add_mutually_exclusive_group()
    workers.add_argument("--workers", type=int_in(1, MAX_WORKERS), default=None, metavar="W",
                         help="local worker processes (default: [collection] workers of the config)")
    workers.add_argument("--scheduler", type=scheduler_address, default=None, metavar="tcp://HOST:PORT",
                         help="run on a Dask cluster")
    workers.add_argument("--dask-local", type=int_in(1, MAX_WORKERS), default=None, metavar="N",
                         help="start a Dask LocalCluster with N workers")
    p.add_argument("--config", default="quick", help="preset (quick, paper) or TOML file for robot/input settings")
    p.add_argument("--robot", default=None, choices=tuple(ROBOT_FACTORIES), help="override [robot] factory")
    p.add_argument("--start", default=None, metavar="Y1,Y2,THETA", help="start pose in mm, mm, deg")
    p.add_argument("--chunk-steps", type=int_in(1, MAX_STEPS), default=None, help="rows per flushed chunk/checkpoint")
    p.add_argument("--on-failure", default=None, choices=ON_FAILURE,
                   help="a failing simulator step stops with an error (default) or ends the trajectory there")
    p.add_argument("--clean", action="store_true",
                   help="collect without the config's [measurement] model (no sensor/actuation noise)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress display (when stderr is not a terminal it is one line per 10%% anyway)")
    p.add_argument("--yes", action="store_true", help="run a collection estimated to be huge (> 12 h or > half the memory)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ...errors import ConfigError
    from ..experiment.collect import TrajectorySpec, collect_many
    from ..experiment.config import load_config
    from ..experiment.executors import make_executor
    from ..experiment.collect import check_existing
    from ..experiment.plan import check_collection_size, collection_estimate, coverage_lattice_settings, robot_settings

    out = check_output_dir(args.out)
    config = load_config(args.config)
    if args.robot:
        config = config.with_robot(args.robot)
    c = config.collection
    if args.seed + args.trajectories - 1 > MAX_SEED:
        raise ConfigError(f"--seed {args.seed} + --trajectories {args.trajectories} exceeds the largest seed {MAX_SEED}")
    start = tuple(c.start_pose)
    if args.start:
        try:
            start = tuple(float(v) for v in args.start.split(","))
        except ValueError:
            raise ConfigError(f"--start must be Y1,Y2,THETA (mm, mm, deg), got {args.start!r}") from None
        if len(start) != 3:
            raise ConfigError(f"--start must be Y1,Y2,THETA (mm, mm, deg), got {args.start!r}")
    options = {"lattice": coverage_lattice_settings(config), **c.map_tracking} if args.policy == "map-tracking" else {}
    specs = [TrajectorySpec(name=f"{args.policy}-seed{seed}", policy=args.policy, steps=args.steps, seed=seed,
                            start_pose=start, input_low_mm=c.input_low_mm, input_high_mm=c.input_high_mm,
                            robot=robot_settings(config), policy_options=options,
                            chunk_steps=args.chunk_steps or c.chunk_steps,
                            on_failure=args.on_failure or c.on_failure,
                            measurement={} if args.clean else config.measurement.model_settings())
             for seed in range(args.seed, args.seed + args.trajectories)]
    workers = args.workers or args.dask_local or c.workers
    progress = c.progress and not args.no_progress
    check_existing(specs, out)
    check_collection_size(collection_estimate(specs, workers, yes=args.yes), out, yes=args.yes)
    if args.scheduler or args.dask_local or (workers > 1 and len(specs) > 1):
        with make_executor(workers=min(workers, len(specs)), scheduler=args.scheduler,
                           dask_local=args.dask_local) as executor:
            results = collect_many(specs, out, executor, progress=progress)
    else:
        results = collect_many(specs, out, None, progress=progress)
    for r in results:
        print(json.dumps(r.summary()))
    return 0
