"""``softsim train``: learn the DL model (eqs 3, 4, 9, combined with eq 11) from trajectory files.

Any CSV/NPZ in the trajectory format of :mod:`learning.data` works (simulated or a real robot's
log)::

    softsim train --data out/data/train --out model.npz
"""
from __future__ import annotations

import json

from ...arguments import MAX_PASSES, check_output_file, int_in


def register(subparsers):
    p = subparsers.add_parser("train", help="train the deterministic-learning model on trajectories",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--data", required=True, nargs="+", metavar="FILE_OR_DIR", help="training trajectories")
    p.add_argument("--out", required=True, metavar="MODEL.npz", help="model file to write")
    p.add_argument("--config", default="paper", help="preset or TOML whose [learning] table is used (default paper)")
    p.add_argument("--passes", type=int_in(1, MAX_PASSES), default=None, help="override [learning] passes")
    p.add_argument("--input-range", default=None, metavar="LOW,HIGH",
                   help="cable-pull range in mm used to normalise l1, l2 (default: the config's, 0,30)")
    from ..experiment.datasets import add_view_argument

    add_view_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..experiment.train import coverage_of, save_model, train_dl
    from ..experiment.datasets import learning_config, parse_range, read_named

    check_output_file(args.out)
    config = learning_config(args)
    if args.input_range:
        low, high = parse_range(args.input_range, "--input-range")
        config = config.replace(collection={"input_low_mm": low, "input_high_mm": high})
    trajectories = read_named(args.data, args.view)
    model, info = train_dl(trajectories, config)
    path = save_model(model, args.out)
    from ..experiment.plan import coverage_lattice

    lattice = coverage_lattice(config)
    coverage = {n: coverage_of(model, t, config.learning.coverage_threshold, lattice) for n, t in trajectories.items()}
    print(json.dumps({"model": str(path), "trajectories": info["pairs"], "nodes": info["nodes"],
                      "passes": config.learning.passes, "wall_s": round(info["wall_s"], 3),
                      "coverage_theta0": {n: round(c["slice"], 4) for n, c in coverage.items()}}))
    return 0
