"""``softsim evaluate``: Table I -- the DL model and the baselines scored on test trajectories.

    softsim evaluate --train out/data/train --test out/data/test [--model model.npz] --out results/

Without ``--model`` the DL model is trained on ``--train`` first. The improved DL (``DL_rls``,
:mod:`learning.recursive`) is scored beside it: the one of ``--improved-model`` (an experiment's
``model_rls.npz``), else trained on ``--train`` as the experiment trains it
(:func:`softsim.apps.experiment.train.train_dl_improved`: the config's ``[learning] improved_*``
lattice, its width and ridge chosen on held-out blocks of steps, the DL model's state normaliser);
``--no-improved``, or ``[learning] improved = false`` in the config, leaves it out. The baselines
are always fitted on ``--train``. Writes ``table1.csv``/``.md``, ``table1_physical.csv``/``.md`` and
``evaluation.json`` (and the increment/rollout figures with ``--figures``).
"""
from __future__ import annotations

import json

from ...arguments import MAX_PASSES, check_output_dir, int_in


def register(subparsers):
    p = subparsers.add_parser("evaluate", help="score DL and the baselines on test trajectories (Table I)",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--train", required=True, nargs="+", metavar="FILE_OR_DIR", help="training trajectories")
    p.add_argument("--test", required=True, nargs="+", metavar="FILE_OR_DIR", help="test trajectories")
    p.add_argument("--model", default=None, metavar="MODEL.npz", help="a trained DL model (default: train one)")
    p.add_argument("--improved-model", default=None, metavar="MODEL_RLS.npz",
                   help="a trained improved DL model to score as DL_rls (default: train one, as softsim experiment does)")
    p.add_argument("--no-improved", action="store_true",
                   help="leave the improved DL (DL_rls) out (training it on the paper preset's 17^3 lattice takes minutes)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--config", default="paper", help="preset or TOML for [learning]/[evaluation] (default paper)")
    p.add_argument("--passes", type=int_in(1, MAX_PASSES), default=None, help="override [learning] passes (when training)")
    p.add_argument("--baselines", default=None, metavar="NAMES",
                   help="comma-separated baselines (default: the config's; 'none' for DL only)")
    p.add_argument("--figures", action="store_true", help="also draw the increments and rollout figures")
    from ..experiment.datasets import add_view_argument

    add_view_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from ...errors import ConfigError
    from learning.names import BASELINE_NAMES
    from ..experiment.evaluate import evaluate, write_tables
    from ..experiment.report import write_summary
    from ..experiment.train import train_dl, train_dl_improved
    from ..experiment.datasets import learning_config, read_named

    out = check_output_dir(args.out)
    config = learning_config(args)
    baselines = list(config.evaluation.baselines)
    if args.baselines is not None:
        baselines = [] if args.baselines.strip() == "none" else [b.strip() for b in args.baselines.split(",") if b.strip()]
        unknown = [b for b in baselines if b not in BASELINE_NAMES]
        if unknown:
            raise ConfigError(f"unknown baselines {unknown}; valid baselines: {', '.join(BASELINE_NAMES)}")
    if args.improved_model and args.no_improved:
        raise ConfigError("--improved-model and --no-improved contradict each other: give one")
    model = load_model_file(args.model) if args.model else None  # a bad file fails before any work
    improved = load_model_file(args.improved_model, "--improved-model") if args.improved_model else None
    train, test = read_named(args.train, args.view), read_named(args.test, args.view)
    if model is None:
        model, _ = train_dl(train, config)
    training_improved = None
    if improved is None and not args.no_improved and config.learning.improved:
        improved, training_improved = train_dl_improved(train, config, model.state_normalizer)
    extra = {} if improved is None else {"DL_rls": improved}
    result = evaluate(model, train, test, baselines, config.evaluation.gpr_max_samples, extra)
    paths = write_tables(result, out)
    figures = {}
    if args.figures:
        from ..experiment.figures import make_figures
        figures = make_figures(model, {}, test, config, out / "figures", result["predictions"])
    summary = {k: result[k] for k in ("table1", "table1_physical", "rollout", "wall_s")}
    summary["improved"] = ({"source": str(args.improved_model)} if args.improved_model else
                           None if training_improved is None else {"source": "trained on --train", **training_improved})
    summary["figures"] = {k: str(v["path"]) for k, v in figures.items()}
    write_summary(summary, out).rename(out / "evaluation.json")
    print(paths["table1"]["md"].read_text(), end="")
    return 0


def load_model_file(path, option: str = "--model"):
    """:func:`learning.model.load_model`, with any unreadable file (missing, truncated, not a model)
    turned into one :class:`~softsim.errors.ConfigError` naming it (and ``option``)."""
    import zipfile
    from pathlib import Path

    from ...errors import ConfigError
    from ..experiment.train import load_model

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{option} {path}: no such file")
    try:
        return load_model(path)
    except ConfigError:
        raise
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile) as exc:
        message = (" ".join(str(exc).split()) or type(exc).__name__).removeprefix(f"{path}: ").removeprefix(
            "not a softsim model file: ")
        raise ConfigError(f"{option} {path}: not a readable softsim model file: {message}") from None
