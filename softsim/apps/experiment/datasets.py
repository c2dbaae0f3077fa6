"""Reading named trajectory sets for the ``train`` and ``evaluate`` commands."""
from __future__ import annotations


def read_named(paths_or_dirs, view: str = "measured") -> dict:
    """Trajectories named by their file stem, from files and/or folders (``*.csv``, ``*.npz``).

    ``view``: of files with ground-truth columns, the measured record or the truth
    (:func:`learning.data.read_trajectory`).
    """
    from learning.data import read_trajectory, trajectory_files
    from learning.errors import DataError

    files = trajectory_files(paths_or_dirs)
    if not files:
        raise DataError(f"no trajectory files (*.csv, *.npz) found in {' '.join(map(str, paths_or_dirs))}")
    named = {}
    for f in files:
        name = f.stem if f.stem not in named else f"{f.parent.name}/{f.stem}"
        named[name] = read_trajectory(f, view=view)
    return named


def parse_range(text, option):
    """``"LOW,HIGH"`` -> (low, high) finite floats with low < high."""
    import math

    from ...errors import ConfigError

    try:
        low, high = (float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"{option} must be LOW,HIGH in mm, got {text!r}") from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ConfigError(f"{option} needs finite LOW,HIGH in mm, got {text!r}")
    if not low < high:
        raise ConfigError(f"{option} needs LOW < HIGH, got {text!r}")
    return low, high


def learning_config(args):
    """The configuration named by ``--config`` with ``--passes`` applied."""
    from .config import load_config

    config = load_config(args.config)
    if getattr(args, "passes", None) is not None:
        config = config.replace(learning={"passes": args.passes})
    return config


def add_view_argument(parser):
    """``--view measured|truth``: which record of a measured collection to read."""
    from learning.data import VIEWS

    parser.add_argument("--view", default=VIEWS[0], choices=VIEWS,
                        help="of files collected through a measurement model: the measured record (commanded "
                             "inputs, sensor poses; default) or the simulator's truth")
