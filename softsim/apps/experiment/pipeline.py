"""``run_experiment(config, out_dir)``: collect -> train -> evaluate -> figures -> convergence -> control -> comparison -> report.

The output folder::

    OUT/config.toml            the full settings used (re-run with --config OUT/config.toml)
    OUT/data/train/*.csv|json  training trajectories (random and map-tracking input)
    OUT/data/test/*.csv|json   test trajectories (random input)
    OUT/model.npz              the combined DL model (eq 11), clean data
    OUT/model_rls.npz          the improved DL (RLS, information-weighted combination), clean data
    OUT/table1.csv, table1.md  Table I: error E per test trajectory and state (normalised units)
    OUT/table1_physical.*      the same errors in mm and degrees
    OUT/*_realistic.*          the same for the realistic regime (with [measurement] enabled)
    OUT/figures/*.png          excitation maps (Figs 4-5), increments (Fig 6), rollout, paths,
                               convergence, coverage curves
    OUT/control/               closed-loop tracking with DL, DL_rls, the best baseline and the
                               oracle (``[control]``, :mod:`softsim.apps.experiment.control_stage`):
                               control.md/.csv/.json, path.png, the executed trajectories
    OUT/comparison/            the same experiment, small, on a second robot (``[comparison]``,
                               :mod:`softsim.apps.experiment.comparison`), and motion.json
    OUT/report.md              the report; OUT/summary.json the key numbers for scripts

Regimes: *clean* trains and tests on the simulator's truth; with ``[measurement] enabled`` the
same trajectories also give the *realistic* regime, trained and tested on the measured record
(commanded inputs, noisy poses; :mod:`softsim.apps.experiment.measurement`). Both are reported
side by side, with the ratio of each DL model's error to the best baseline per row.

Every stage is restartable: collection resumes (see :mod:`softsim.apps.experiment.collect`), and
so does the control stage (the oracle's simulated steps and every finished planner are kept), so
re-running an interrupted experiment with the same settings continues where it stopped.
"""
from __future__ import annotations

import time
from contextlib import contextmanager

import numpy as np
from pathlib import Path

from ...errors import ConfigError
from ...io.atomic import atomic_write
from .collect import check_existing, collect_many
from .config import ExperimentConfig, dump_toml, load_config, portable_source
from .executors import make_executor
from .plan import coverage_lattice, trajectory_plan
from .table import PAPER_BASELINES, ratios_to_best

STAGES = ("collect", "train", "evaluate", "figures", "convergence", "control", "comparison", "report")
#: The models of the paper's Table I: DL and the five Matlab baselines (ridge_rbf is ours).
PAPER_MODELS = ("DL", *PAPER_BASELINES)
#: Regime -> the view of the trajectory files it reads (:func:`learning.data.read_trajectory`).
REGIMES = {"clean": "truth", "realistic": "measured"}


def regimes_of(config: ExperimentConfig) -> tuple:
    """The regimes a configuration reports: clean, and realistic when ``[measurement]`` is enabled."""
    return tuple(REGIMES) if config.measurement.enabled else ("clean",)


def regime_suffix(regime: str) -> str:
    """File-name suffix of a regime's outputs (``""`` for clean, ``"_realistic"``)."""
    return "" if regime == "clean" else f"_{regime}"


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
    from .report import robot_model, software_versions, write_report
    from .train import coverage_of, save_model, train_dl, train_dl_improved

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
    regimes = {}
    for regime in regimes_of(config):
        view = REGIMES[regime]
        regimes[regime] = {"train": _read(out / "data" / "train", plan["train"], view),
                           "test": _read(out / "data" / "test", plan["test"], view)}
    train_trajs, test_trajs = regimes["clean"]["train"], regimes["clean"]["test"]

    with stage("train"):
        for regime, r in regimes.items():
            suffix = regime_suffix(regime)
            r["model"], r["training"] = train_dl(r["train"], config)
            save_model(r["model"], out / f"model{suffix}.npz")
            r["extra"], r["training_improved"] = {}, None
            if config.learning.improved:
                rls, r["training_improved"] = train_dl_improved(r["train"], config, r["model"].state_normalizer)
                save_model(rls, out / f"model{suffix}_rls.npz")
                r["extra"]["DL_rls"] = rls
    model, train_info = regimes["clean"]["model"], regimes["clean"]["training"]
    with stage("evaluate"):
        for regime, r in regimes.items():
            r["evaluation"] = evaluate(r["model"], r["train"], r["test"], config.evaluation.baselines,
                                       config.evaluation.gpr_max_samples, r["extra"])
            write_tables(r["evaluation"], out, regime_suffix(regime), regime if len(regimes) > 1 else "")
    evaluation = regimes["clean"]["evaluation"]
    figures = {}
    with stage("figures"):
        if config.figures.enabled:
            figures = make_figures(model, train_trajs, test_trajs, config, out / "figures",
                                   evaluation["predictions"])
    lattice = coverage_lattice(config)
    coverage = {name: coverage_of(model, traj, config.learning.coverage_threshold, lattice)
                for name, traj in {**train_trajs, **test_trajs}.items()}
    curves = coverage_curves(config, train_trajs, lattice)
    running_control = None
    if config.control.enabled:   # in a worker process, beside the convergence study (see control_stage)
        from .control_stage import start_control_stage

        log("[control] started (beside the convergence study)")
        running_control = start_control_stage(config, out, evaluation["table1"], progress)
    convergence = {}
    with stage("convergence"), _cancel_on_error(running_control):
        if config.learning.convergence:
            from .convergence import convergence_study
            from .figures import plot_convergence

            for regime, r in regimes.items():
                convergence[regime] = convergence_study(r["train"], r["test"], config, r["model"].state_normalizer,
                                                        r["training_improved"])
                if config.figures.enabled:
                    suffix = regime_suffix(regime)
                    figures[f"convergence{suffix}"] = {
                        "path": plot_convergence(convergence[regime], out / "figures" / f"convergence{suffix}.png",
                                                 f"{regime} data: DL against its least-squares limit", config.figures.dpi),
                        "title": f"Convergence, {regime} data: E vs passes and vs trajectory length"}
    if config.figures.enabled and curves:
        from .figures import plot_coverage_curves

        figures["coverage_curves"] = {
            "path": plot_coverage_curves(curves, config.learning.coverage_threshold,
                                         out / "figures" / "coverage_curves.png", dpi=config.figures.dpi),
            "title": "Coverage of the θ = 0 plane vs steps, per training trajectory"}
    control = None
    with stage("control"):
        if running_control is not None:
            control = running_control.result(log)
            if control.get("figure") and config.figures.enabled:
                figures["control_path"] = {"path": control["figure"],
                                           "title": f"Closed-loop tracking of the {control['reference']['name']} path"}
    comparison = None
    if config.comparison.enabled:
        from .comparison import run_comparison

        with stage("comparison"):
            comparison = run_comparison(config, out, run_experiment, progress, log)
    checks = qualitative_checks(coverage, {k: r["evaluation"]["table1"] for k, r in regimes.items()},
                                plan, config.evaluation.dl_factor, config.evaluation.dl_ridge_factor)
    if control is not None:
        checks.update(control["checks"])
    with stage("report"):
        summary = {
            "name": config.experiment.name,
            "config_source": portable_source(config.source),   # a preset as softsim/configs/NAME.toml
            "config_toml": dump_toml(config),
            "seed": config.experiment.seed,
            "robot": dict(plan["train"][0].robot),
            "robot_model": robot_model(plan["train"][0].robot,
                                       [t.metadata for t in {**train_trajs, **test_trajs}.values()]),
            "trajectories": [{"name": s.name, "role": role, "policy": s.policy, "seed": s.seed,
                              "requested_steps": s.steps,
                              "steps": {**train_trajs, **test_trajs}[s.name].n_steps,
                              "stopped_early": {**train_trajs, **test_trajs}[s.name].metadata.get("stopped_early")}
                             for role in ("train", "test") for s in plan[role]],
            "coverage": coverage,
            "coverage_threshold": config.learning.coverage_threshold,
            "coverage_curves": curves,
            "convergence": convergence,
            "coverage_lattice": {"nodes": lattice.n_nodes, "spacing": config.learning.coverage_lattice_spacing},
            "training": train_info,
            "regimes": {regime: {"view": REGIMES[regime], "table1": r["evaluation"]["table1"],
                                 "table1_physical": r["evaluation"]["table1_physical"],
                                 "training": r["training"], "training_improved": r["training_improved"],
                                 "rollout": r["evaluation"].get("rollout", []),
                                 "evaluation_wall_s": r["evaluation"].get("wall_s", {})}
                        for regime, r in regimes.items()},
            "measurement": config.measurement.model_settings(),
            "table1": evaluation["table1"],
            "table1_physical": evaluation["table1_physical"],
            "rollout": evaluation.get("rollout", []),
            "evaluation_wall_s": evaluation.get("wall_s", {}),
            "collection_timing": collection,
            "figures": {k: {**v, "path": str(Path(v["path"]).relative_to(out))} for k, v in figures.items()},
            "checks": checks,
            "control": control,
            "comparison": comparison,
            "versions": software_versions(),
            "wall_s": wall,
        }
        write_report(summary, out)
    summary["wall_s"] = wall  # now with the report stage's own time
    write_report(summary, out)
    return summary


@contextmanager
def _cancel_on_error(running):
    """Shut a running control stage's worker down if the block fails (what it finished is on disk)."""
    try:
        yield
    except BaseException:
        if running is not None:
            running.cancel()
        raise


def coverage_curves(config, trajectories: dict, lattice) -> dict:
    """θ = 0 coverage vs steps of each trajectory (:func:`softsim.apps.experiment.coverage.coverage_curve`)."""
    from learning.normalization import paper_input_normalizer

    from .coverage import coverage_curve

    c = config.collection
    normalizer = paper_input_normalizer(c.input_low_mm, c.input_high_mm)
    out = {}
    for name, traj in trajectories.items():
        checkpoints = np.unique(np.linspace(0, traj.n_steps, 21).astype(int))
        curve = coverage_curve(traj, lattice, normalizer, config.learning.coverage_threshold, checkpoints)
        out[name] = {"policy": traj.metadata.get("policy"), **curve}
    return out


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


def _read(directory, specs, view="measured"):
    from learning.data import read_trajectory

    return {s.name: read_trajectory(directory / f"{s.name}.csv", view=view) for s in specs}


def _ratio_check(ratios, factor, who, against, regime):
    worst = max(ratios, key=lambda r: r["ratio"])
    values = [r["ratio"] for r in ratios]
    within = sum(v <= factor for v in values)
    return {"passed": worst["ratio"] <= factor, "factor": factor, "regime": regime, "ratios": values,
            "worst_ratio": worst["ratio"], "rows": len(values), "rows_within": within,
            "text": f"{regime} data: {who} / {against} per row of Table I = {min(values):.3g}-{worst['ratio']:.3g}x "
                    f"(limit {factor:g}x; within it in {within} of {len(values)} rows; worst: "
                    f"{worst['trajectory']} {worst['state']} vs {worst['best']})"}


def qualitative_checks(coverage, tables, plan, dl_factor: float = 1.2, ridge_factor: float = 2.0) -> dict:
    """The paper's qualitative results, checked on this run, as ratios that can fail.

    * ``coverage``: the mean θ = 0 coverage of the map-tracking training trajectories exceeds the
      random ones' (Figs 4-5);
    * ``dl_<regime>``: the faithful DL's error over the best of the paper's five baselines, per
      row of Table I, at most ``dl_factor`` in every row (the paper: "our DL model and Model 4
      have the best performance");
    * ``dl_rls_<regime>``: the same for the improved DL (``DL_rls``), when it was run;
    * ``dl_rls_vs_ridge_clean``: on clean data the improved DL's error over ridge-on-RBF's (its
      own least-squares limit) at most ``ridge_factor`` in every row.

    Parameters
    ----------
    tables : dict regime -> Table I rows (or one list of rows: the clean regime)
    """
    if not isinstance(tables, dict):
        tables = {"clean": tables}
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
    for regime, table1 in tables.items():
        for model, who in (("DL", "faithful DL (eqs 3/4/9/11)"), ("DL_rls", "improved DL (RLS, joint)")):
            ratios = ratios_to_best(table1, model)
            if ratios:
                key = f"{'dl' if model == 'DL' else 'dl_rls'}_{regime}"
                checks[key] = _ratio_check(ratios, dl_factor, who, "best of the paper's baselines", regime)
        if regime == "clean":
            ratios = ratios_to_best(table1, "DL_rls", ["ridge_rbf"])
            if ratios:
                checks["dl_rls_vs_ridge_clean"] = _ratio_check(ratios, ridge_factor, "improved DL (RLS, joint)",
                                                               "ridge on RBF (its own limit)", regime)
    return checks


def check_out_dir(out_dir):
    """Refuse an output path that is an existing file or cannot be created (creates nothing)."""
    from ...arguments import check_output_dir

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
        for table in ("control", "comparison"):   # a run from before the table existed
            if f"[{table}]" not in existing.read_text():
                old.pop(table)
                new.pop(table)
        diffs = [f"[{t}] {k}: {old[t].get(k)!r} -> {new[t].get(k)!r}"
                 for t in new for k in sorted(set(old.get(t, {})) | set(new[t])) if old.get(t, {}).get(k) != new[t].get(k)]
        if diffs:
            raise ConfigError(f"{out} holds a run with another configuration ({'; '.join(diffs[:3])}"
                              f"{'; ...' if len(diffs) > 3 else ''}); choose another --out folder, or resume it "
                              f"with --config {existing}")
    plan = trajectory_plan(config)
    check_existing(plan["train"] + plan["test"],
                   [out / "data" / "train"] * len(plan["train"]) + [out / "data" / "test"] * len(plan["test"]))
