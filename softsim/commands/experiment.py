"""``softsim experiment``: the paper's study end to end -- collect, train, evaluate, figures, report.

    softsim experiment --out results/            # the quick preset (<= 10 min on a laptop)
    softsim experiment --config paper --out results-paper/
    softsim experiment --config mine.toml --dask-local 8 --out results/

Re-running the same command after an interruption resumes the collection where it stopped.
"""
from __future__ import annotations


def register(subparsers):
    p = subparsers.add_parser("experiment", help="run the whole experiment and write a report",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="quick", help="preset (quick, paper) or a TOML file (default quick)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--workers", type=int, default=None, help="override [collection] workers")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="collect on a Dask cluster")
    p.add_argument("--dask-local", type=int, default=None, metavar="N", help="collect on a Dask LocalCluster of N workers")
    p.add_argument("--robot", default=None, choices=("inchworm", "fake"), help="override [robot] factory")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args) -> int:
    import warnings

    from ..experiment.config import load_config
    from ..experiment.pipeline import check_out_dir, run_experiment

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
        config = config.replace(robot={"factory": args.robot})
    out = check_out_dir(args.out)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)
        summary = run_experiment(config, out)
    print(f"report: {out / 'report.md'}")
    for check in summary["checks"].values():
        print(f"{'PASS' if check['passed'] else 'FAIL'}: {check['text']}")
    return 0
