"""``run_experiment(config, out_dir)``: collect -> train -> evaluate -> figures -> report.

The output folder::

    OUT/config.toml            the full settings used (re-run with --config OUT/config.toml)
    OUT/data/train/*.csv|json  training trajectories (random and map-tracking input)
    OUT/data/test/*.csv|json   test trajectories (random input)
    OUT/model.npz              the combined DL model (eq 11)
    OUT/table1.csv, table1.md  Table I: error E per test trajectory and state (normalised units)
    OUT/table1_physical.*      the same errors in mm and degrees
    OUT/figures/*.png          excitation maps (Figs 4-5), increments (Fig 6), rollout, paths
    OUT/report.md              the report; OUT/summary.json the key numbers for scripts

Every stage is restartable: collection resumes (see :mod:`softsim.apps.experiment.collect`), so
re-running an interrupted experiment with the same settings continues where it stopped.
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from pathlib import Path

from ...errors import ConfigError
from ...io.atomic import atomic_write
from .collect import check_existing, collect_many
from .config import ExperimentConfig, dump_toml, load_config
from .executors import make_executor
from .plan import coverage_lattice, trajectory_plan

STAGES = ("collect", "train", "evaluate", "figures", "report")
#: The models of the paper's Table I: DL and the five Matlab baselines (ridge_rbf is ours).
PAPER_MODELS = ("DL", "tree", "tree_ensemble", "gpr", "svr_rbf", "svr_linear")


def run_experiment(config: ExperimentConfig | str | Path, out_dir, progress: bool | None = None,
                   log=print) -> dict:
    """Run the whole study of the paper with ``config``; write everything into ``out_dir``.

    Parameters
    ----------
    config : ExperimentConfig, preset name or TOML path
    out_dir : path-like
    progress : bool, optional
        Progress bars (default: ``[collection] progress``).
    log : callable
        Receives one line per stage (``print`` by default; ``lambda *_: None`` for silence).

    Returns
    -------
    dict
        The summary also written to ``summary.json``.
    """
    from .evaluate import evaluate, write_tables
    from .figures import make_figures
    from .report import software_versions, write_report
    from .train import coverage_of, save_model, train_dl

    if not isinstance(config, ExperimentConfig):
        config = load_config(config)
    out = Path(out_dir)
    check_run_folder(config, out)  # before anything is written
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "config.toml", dump_toml(config))
    progress = config.collection.progress if progress is None else progress
    plan = trajectory_plan(config)
    wall = {}

    @contextmanager
    def stage(name):
        log(f"[{name}] ...")
        t0 = time.perf_counter()
        yield
        wall[name] = time.perf_counter() - t0
        log(f"[{name}] done in {wall[name]:.1f} s")

    with stage("collect"):
        collection = _collect(config, plan, out / "data", progress)
    train_trajs = _read(out / "data" / "train", plan["train"])
    test_trajs = _read(out / "data" / "test", plan["test"])

    with stage("train"):
        model, train_info = train_dl(train_trajs, config)
        save_model(model, out / "model.npz")
    with stage("evaluate"):
        evaluation = evaluate(model, train_trajs, test_trajs, config.evaluation.baselines,
                              config.evaluation.gpr_max_samples)
        write_tables(evaluation, out)
    figures = {}
    with stage("figures"):
        if config.figures.enabled:
            figures = make_figures(model, train_trajs, test_trajs, config, out / "figures",
                                   evaluation["predictions"])
    lattice = coverage_lattice(config)
    coverage = {name: coverage_of(model, traj, config.learning.coverage_threshold, lattice)
                for name, traj in {**train_trajs, **test_trajs}.items()}
    with stage("report"):
        summary = {
            "name": config.experiment.name,
            "config_source": config.source,
            "config_toml": dump_toml(config),
            "seed": config.experiment.seed,
            "robot": dict(plan["train"][0].robot),
            "trajectories": [{"name": s.name, "role": role, "policy": s.policy, "seed": s.seed,
                              "requested_steps": s.steps,
                              "steps": {**train_trajs, **test_trajs}[s.name].n_steps,
                              "stopped_early": {**train_trajs, **test_trajs}[s.name].metadata.get("stopped_early")}
                             for role in ("train", "test") for s in plan[role]],
            "coverage": coverage,
            "coverage_threshold": config.learning.coverage_threshold,
            "coverage_lattice": {"nodes": lattice.n_nodes, "spacing": config.learning.coverage_lattice_spacing},
            "training": train_info,
            "table1": evaluation["table1"],
            "table1_physical": evaluation["table1_physical"],
            "rollout": evaluation.get("rollout", []),
            "evaluation_wall_s": evaluation.get("wall_s", {}),
            "collection_timing": collection,
            "figures": {k: {**v, "path": str(Path(v["path"]).relative_to(out))} for k, v in figures.items()},
            "checks": qualitative_checks(coverage, evaluation["table1"], plan),
            "versions": software_versions(),
            "wall_s": wall,
        }
        write_report(summary, out)
    summary["wall_s"] = wall  # now with the report stage's own time
    write_report(summary, out)
    return summary


def _collect(config, plan, data_dir, progress):
    """Collect all trajectories in worker processes (never in this process: Taichi and threads)."""
    c = config.collection
    specs = sorted(plan["train"] + plan["test"], key=lambda s: -s.steps)  # longest first: balance
    dirs = [data_dir / ("train" if s in plan["train"] else "test") for s in specs]
    t0 = time.perf_counter()
    with make_executor(workers=min(c.workers, len(specs)), scheduler=c.scheduler or None,
                       dask_local=c.dask_local or None) as executor:
        workers = getattr(executor, "workers", c.workers)
        results = collect_many(specs, dirs, executor, progress=progress)
    step_times = [t for r in results for t in r.step_times_s]
    import statistics
    return {"workers": workers, "wall_s": time.perf_counter() - t0, "steps_run": len(step_times),
            "median_step_s": statistics.median(step_times) if step_times else None,
            "trajectories": [r.summary() for r in results]}


def _read(directory, specs):
    from learning.data import read_trajectory

    return {s.name: read_trajectory(directory / f"{s.name}.csv") for s in specs}


def qualitative_checks(coverage, table1, plan) -> dict:
    """The paper's two qualitative results, checked on this run.

    * ``coverage``: the mean θ = 0 coverage of the map-tracking training trajectories exceeds the
      random ones' (Figs 4-5);
    * ``dl_among_best``: DL ranks first or second among the paper's models (DL and the five
      Matlab baselines; ``ridge_rbf`` is left out: it is DL's own converged limit) in at least two
      thirds of the rows of Table I (the paper: "our DL model and Model 4 have the best
      performance").
    """
    checks = {}
    def mean(policy, key):
        values = [coverage[s.name][key] for s in plan["train"] if s.policy == policy]
        return sum(values) / len(values) if values else None

    r, m = mean("random", "slice"), mean("map-tracking", "slice")
    if r is not None and m is not None:
        rw, mw = mean("random", "whole"), mean("map-tracking", "whole")
        checks["coverage"] = {"passed": m > r, "random": r, "map_tracking": m, "random_whole": rw,
                              "map_tracking_whole": mw,
                              "text": f"map-tracking input covers more of the θ = 0 map than random input "
                                      f"({100 * m:.0f}% vs {100 * r:.0f}%, mean over training trajectories; "
                                      f"whole lattice {100 * mw:.0f}% vs {100 * rw:.0f}%)"}
    ranks, ratios = [], []
    for row in table1:
        values = {k: v for k, v in row.items() if k in PAPER_MODELS and v is not None}
        if "DL" in values and len(values) > 1:
            ranks.append(1 + sum(v < values["DL"] for v in values.values()))
            ratios.append(values["DL"] / min(values.values()))
    if ranks:
        top2 = sum(r <= 2 for r in ranks)
        n_models = len(values)
        checks["dl_among_best"] = {
            "passed": top2 >= (2 * len(ranks)) / 3, "ranks": ranks, "rows_top2": top2, "rows": len(ranks),
            "models": n_models, "worst_ratio_to_best": max(ratios),
            "text": f"DL is among the best of the paper's {n_models} models: in the top 2 in {top2} of {len(ranks)} rows "
                    f"(best in {sum(r == 1 for r in ranks)}; its error is {min(ratios):.2g}-{max(ratios):.2g} x "
                    f"the row's best)"}
    return checks


def check_out_dir(out_dir):
    """Refuse an output path that is an existing file or cannot be created (creates nothing)."""
    from ...commands._args import check_output_dir

    return check_output_dir(out_dir, "--out")


#: ``[collection]`` keys that decide how a run executes, not what it computes: a re-run of an
#: existing run folder may change them.
EXECUTION_KEYS = ("workers", "scheduler", "dask_local", "progress", "chunk_steps")


def check_run_folder(config: ExperimentConfig, out_dir) -> None:
    """Refuse, before anything is written, to run ``config`` into a folder that holds another run.

    The folder's ``config.toml`` (if any) must equal ``config`` except for :data:`EXECUTION_KEYS`,
    and every trajectory file already in ``data/`` must belong to this configuration's plan.

    Raises
    ------
    ConfigError
        Naming the folder and the first settings that differ.
    """
    out = Path(out_dir)
    existing = out / "config.toml"
    if existing.exists():
        try:
            previous = load_config(existing)
        except ConfigError as exc:
            raise ConfigError(f"{out} holds a run whose config.toml is unreadable ({exc}); "
                              "choose another --out folder") from None
        old, new = previous.to_dict(), config.to_dict()
        for d in (old, new):
            for key in EXECUTION_KEYS:
                d["collection"].pop(key, None)
        diffs = [f"[{t}] {k}: {old[t].get(k)!r} -> {new[t].get(k)!r}"
                 for t in new for k in sorted(set(old.get(t, {})) | set(new[t])) if old.get(t, {}).get(k) != new[t].get(k)]
        if diffs:
            raise ConfigError(f"{out} holds a run with another configuration ({'; '.join(diffs[:3])}"
                              f"{'; ...' if len(diffs) > 3 else ''}); choose another --out folder, or resume it "
                              f"with --config {existing}")
    plan = trajectory_plan(config)
    check_existing(plan["train"] + plan["test"],
                   [out / "data" / "train"] * len(plan["train"]) + [out / "data" / "test"] * len(plan["test"]))
