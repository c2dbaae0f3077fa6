"""``softsim experiment``: the paper's study end to end -- collect, train, evaluate, figures, report.

    softsim experiment --out results/            # the quick preset (<= 10 min on a laptop)
    softsim experiment --config paper --out results-paper/
    softsim experiment --config mine.toml --dask-local 8 --out results/

Re-running the same command after an interruption resumes the collection where it stopped.
A folder that holds a run of another configuration is refused before anything is written. A
collection estimated to take more than a minute prints its size first; a huge one needs ``--yes``.
"""
from __future__ import annotations

from ...arguments import MAX_WORKERS, int_in, scheduler_address
from ..experiment.robots import ROBOT_FACTORIES


def register(subparsers):
    p = subparsers.add_parser("experiment", help="run the whole experiment and write a report",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="quick", help="preset (quick, paper) or a TOML file (default quick)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int_in(1, MAX_WORKERS), default=None, help="override [collection] workers")
    where.add_argument("--scheduler", type=scheduler_address, default=None, metavar="tcp://HOST:PORT",
                       help="collect on a Dask cluster")
    where.add_argument("--dask-local", type=int_in(1, MAX_WORKERS), default=None, metavar="N",
                       help="collect on a Dask LocalCluster of N workers")
    p.add_argument("--robot", default=None, choices=tuple(ROBOT_FACTORIES), help="override [robot] factory")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress display (when stderr is not a terminal it is one line per 10%% anyway)")
    p.add_argument("--yes", action="store_true", help="run a collection estimated to be huge (> 12 h or > half the memory)")
    p.set_defaults(func=run)


def run(args) -> int:
    import warnings

    from ..experiment.config import load_config
    from ..experiment.pipeline import check_out_dir, check_run_folder, run_experiment
    from ..experiment.plan import check_collection_size, collection_estimate, trajectory_plan

    out = check_out_dir(args.out)
    config = load_config(args.config)
    collection = {}
    if args.workers is not None:
        collection["workers"] = args.workers
    if args.scheduler:
        collection.update(scheduler=args.scheduler, dask_local=0)
    if args.dask_local:
        collection.update(dask_local=args.dask_local, scheduler="")
    if args.no_progress:
        collection["progress"] = False
    if collection:
        config = config.replace(collection=collection)
    if args.robot:
        config = config.with_robot(args.robot)
    check_run_folder(config, out)
    plan = trajectory_plan(config)
    c = config.collection
    check_collection_size(collection_estimate(plan["train"] + plan["test"], c.dask_local or c.workers, yes=args.yes),
                          out, yes=args.yes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)
        summary = run_experiment(config, out)
    print(f"report: {out / 'report.md'}")
    for check in summary["checks"].values():
        print(f"{'PASS' if check['passed'] else 'FAIL'}: {check['text']}")
    return 0
