"""``report.md`` and ``summary.json``: what was run, how long it took, what came out.

:func:`write_report` takes the summary dict assembled by :func:`softsim.apps.experiment.pipeline.run_experiment`
(settings, seeds, coverage, wall times, tables, figure paths, checks) and writes

* ``summary.json`` -- the summary itself, for scripts;
* ``report.md``    -- a short human-readable report embedding the figures and Table I.
"""
from __future__ import annotations

import json
import os
import platform
import sys
from pathlib import Path

from .table import table_markdown

_PACKAGES = ("numpy", "scipy", "scikit-learn", "taichi", "matplotlib", "pypardiso", "dask", "distributed", "tqdm")


def software_versions() -> dict:
    """Versions of Python, softsim, learning and the main dependencies (absent ones omitted)."""
    from importlib import metadata

    import learning

    from ... import __version__

    versions = {"python": sys.version.split()[0], "platform": platform.platform(), "softsim": __version__,
                "learning": getattr(learning, "__version__", "?"), "cpu_count": os.cpu_count()}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return versions


def robot_model(settings: dict, metadata=()) -> dict:
    """Which robot ran, for ``summary.json`` (``robot_model``) and the report's first lines.

    Parameters
    ----------
    settings : dict
        The ``[robot]`` table (``factory``, ``target_tets``, ``mode``, ``params``).
    metadata : iterable of dict
        The collected trajectories' sidecars: their ``mesh`` entries say which mesh(es) ran.

    Returns
    -------
    dict
        :func:`softsim.apps.experiment.robots.describe_robot` (``factory``, ``model``, ``floor``,
        ``contact_mode``, ``gravity``, ``element_order``, ``target_tets``), ``mode``, and
        ``meshes``: one entry per distinct mesh (``n_tets``, ``n_vertices``, ``sha256``,
        ``file``, ``source``), ``mesh_tets``: their tet counts.
    """
    from .robots import describe_robot

    meshes = {}
    for m in metadata:
        mesh = (m or {}).get("mesh")
        if mesh and mesh.get("sha256") not in meshes:
            meshes[mesh.get("sha256")] = {k: mesh.get(k) for k in ("n_tets", "n_vertices", "sha256", "file", "source")}
    record = {**describe_robot(settings), "mode": settings.get("mode") if settings.get("factory") != "fake" else None}
    record["meshes"] = list(meshes.values())
    record["mesh_tets"] = [m["n_tets"] for m in meshes.values()]
    return record


def write_summary(summary: dict, out_dir) -> Path:
    """Write ``summary.json`` (sorted keys, no NaN: missing values are ``null``; paths inside
    ``out_dir`` relative to it)."""
    from ...io.paths import relative_to_folder
    path = Path(out_dir) / "summary.json"
    summary = relative_to_folder(_jsonable(summary), out_dir)   # paths inside the run folder: relative to it
    path.write_text(json.dumps(summary, indent=2, sort_keys=True, allow_nan=False) + "\n")
    return path


def write_report(summary: dict, out_dir) -> Path:
    """Write ``report.md`` (and ``summary.json``) into ``out_dir``; returns the report's path."""
    out = Path(out_dir)
    write_summary(summary, out)
    s = summary
    lines = [f"# softsim experiment `{s['name']}`", ""]
    lines += [f"Configuration: `{s['config_source']}` (full settings in [`config.toml`](config.toml)). "
              f"Robot: `{s['robot']['factory']}` ({_robot_text(s['robot'], s.get('robot_model'))}){_mesh_text(out)}. "
              f"Total wall time "
              f"{_duration(sum(s['wall_s'].values()))}.", ""]
    checks = s.get("checks", {})
    if checks:
        lines += ["## The paper's qualitative results", ""]
        for check in checks.values():
            lines.append(f"- {'✅' if check['passed'] else '❌'} {check['text']}")
        lines.append("")
    early = [t for t in s["trajectories"] if t.get("stopped_early")]
    if early:
        lines += ["## ⚠ Trajectories that ended early (simulator failure, on_failure = \"truncate\")", ""]
        for t in early:
            lines.append(f"- `{t['name']}`: {t['steps']} of {t['requested_steps']} steps; "
                         f"{t['stopped_early']['error'][:300]}")
        lines.append("")
    lines += ["## Wall time per stage", "", "| stage | wall time |", "|---|---:|"]
    lines += [f"| {stage} | {_duration(t)} |" for stage, t in s["wall_s"].items()]
    coll = s.get("collection_timing", {})
    if coll.get("median_step_s") is not None:
        lines += ["", f"Collection: {coll['steps_run']} simulated steps, median {1e3 * coll['median_step_s']:.3g} ms "
                  f"per step, {coll['workers']} worker(s)."]
    lines += ["", "## Trajectories and seeds", "",
              "| trajectory | role | policy | steps | seed | coverage θ=0 | coverage (lattice) |",
              "|---|---|---|---:|---:|---:|---:|"]
    for t in s["trajectories"]:
        cov = s["coverage"].get(t["name"])
        cov_text = (f"{100 * cov['slice']:.1f}% | {100 * cov['whole']:.1f}%" if cov else " | ")
        lines.append(f"| {t['name']} | {t['role']} | {t['policy']} | {t['steps']} | {t['seed']} | {cov_text} |")
    cl = s.get("coverage_lattice", {})
    lines += ["", f"Coverage = fraction of the nodes of the {cl.get('nodes', '?')}-node lattice (spacing "
                  f"{cl.get('spacing', '?')}, normalised units) whose maximum activation along the trajectory is "
                  f"at least {s['coverage_threshold']:g}.", ""]
    lines += _regime_lines(s)
    clean_label = " — clean data" if len(s.get("regimes", {})) > 1 else ""
    lines += [f"## Table I{clean_label}: error E of the one-step increment (normalised units)", "",
              table_markdown(s["table1"]), "",
              "E = sqrt(Σ (f̂(x) − (x[k+1] − x[k]))² / k) per state on data normalised to [−1.2, 1.2] "
              "(paper VI-D); the lowest value of each row in bold.", "",
              "### The same errors in physical units (mm, degrees)", "", table_markdown(s["table1_physical"]), ""]
    for regime, r in s.get("regimes", {}).items():
        if regime == "clean":
            continue
        lines += [f"## Table I — {regime} data (normalised units)", "",
                  f"Trained and tested on the {r['view']} record (measurement model: "
                  f"{_measurement_text(s.get('measurement', {}))}).", "", table_markdown(r["table1"]), "",
                  f"### {regime.capitalize()} data in physical units (mm, degrees)", "",
                  table_markdown(r["table1_physical"]), ""]
    if s.get("rollout"):
        lines += ["### Open-loop rollout of the DL model (inputs only)", "",
                  "| test trajectory | steps | final position error (mm) | final θ error (deg) | RMS position error (mm) |",
                  "|---|---:|---:|---:|---:|"]
        for r in s["rollout"]:
            lines.append(f"| {r['trajectory']} | {r['steps']} | {r['final_position_error_mm']:.3g} | "
                         f"{r['final_theta_error_deg']:.3g} | {r['rms_position_error_mm']:.3g} |")
        lines.append("")
    lines += _control_lines(s.get("control"))
    lines += comparison_lines(s)
    if s.get("figures"):
        lines += ["## Figures", ""]
        for key, fig in s["figures"].items():
            lines += [f"### {fig['title']}", "", f"![{key}]({fig['path']})", ""]
    lines += ["## Settings", "", "```toml", s.get("config_toml", "").strip(), "```", "",
              "## Software", "", "| package | version |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in s["versions"].items()]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _robot_label(robot: dict) -> str:
    return f"`{robot.get('factory')}`"


def comparison_lines(s) -> list:
    """The ``[comparison]`` section: per-step motion at fixed pulls and Table I (physical units),
    the main robot beside the comparison robot."""
    c = s.get("comparison")
    if not c:
        return []
    main, other = _robot_label(s["robot"]), _robot_label(c["robot"])
    if main == other:
        main, other = f"{main} (main)", f"{other} (comparison)"
    lines = [f"## What the robot model changes: {main} beside {other}", "",
             f"The same gait on the two robots ({_robot_text(s['robot'], s.get('robot_model'))}; and "
             f"{_robot_text(c['robot'], c.get('robot_model'))}). One step from rest at fixed pulls "
             "(lowest point: the body's lowest vertex during the pull; below 0 mm it is under the floor):", "",
             "| l1, l2 (mm) | robot | Δy1 (mm) | Δy2 (mm) | Δθ (deg) | tensions (N) | lowest point (mm) | step (s) |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for a, b in zip(c["motion"]["main"], c["motion"]["comparison"]):
        for who, row in ((main, a), (other, b)):
            tensions = ", ".join(f"{t:.3g}" for t in row["tensions_N"]) if row.get("tensions_N") else ""
            low = "" if row.get("lowest_point_mm") is None else f"{row['lowest_point_mm']:.3g}"
            lines.append(f"| {row['l1_mm']:g}, {row['l2_mm']:g} | {who} | {row['dy1_mm']:.3g} | {row['dy2_mm']:.3g} | "
                         f"{row['dtheta_deg']:.3g} | {tensions} | {low} | {row['wall_s']:.3g} |")
    plan = ", ".join(f"{t['name']} ({t['steps']})" for t in c["trajectories"])
    lines += ["", f"Table I in physical units (mm, degrees) of the two robots. The comparison robot's models "
              f"were trained on its own small collection ({plan} steps: the main plan's first random "
              "trajectories, same seeds), so the rows compare like with like only for the test "
              "trajectories both ran; its training data are fewer.", ""]
    ours = {(r["trajectory"], r["state"]): r for r in s["table1_physical"]}
    lines += ["| test trajectory | state | DL " + main + " | DL " + other + " | best baseline " + main +
              " | best baseline " + other + " |", "|---|---|---:|---:|---:|---:|"]
    for row in c["table1_physical"]:
        mine = ours.get((row["trajectory"], row["state"]))
        if mine is None or mine["steps"] != row["steps"]:
            continue
        lines.append(f"| {row['trajectory']} ({row['steps']}) | {row['state']} | {_cell(mine.get('DL'))} | "
                     f"{_cell(row.get('DL'))} | {_best_text(mine)} | {_best_text(row)} |")
    lines += ["", f"The comparison run's own report: [`comparison/report.md`](comparison/report.md).", ""]
    return lines


def _cell(value):
    return "" if value is None else f"{value:.4g}"


def _best_text(row):
    from .table import PAPER_BASELINES

    values = {m: row.get(m) for m in PAPER_BASELINES if row.get(m) is not None}
    if not values:
        return ""
    best = min(values, key=values.get)
    return f"{values[best]:.4g} ({best})"


def _control_lines(c):
    """The control stage's table (mm, degrees), its baseline choice and its checks."""
    if not c:
        return []
    from ..control.report import table_markdown as control_table

    lines = ["## Closed-loop control with the learned models", "",
             control_table(c["rows"], c.get("caption", "")).rstrip(), ""]
    b = c.get("baseline")
    if b:
        scores = ", ".join(f"{k} {v:.3g}" for k, v in sorted(b.get("geometric_mean_E", {}).items(), key=lambda kv: kv[1]))
        lines.append(f"- Baseline `{b['name']}`: {b['why']}{f' ({scores})' if scores else ''}.")
    o = c.get("oracle") or {}
    if o:
        exact = o.get("exact")
        lines.append(f"- Oracle: {o.get('simulated_steps')} simulated candidate steps in {o.get('wall_s', 0):.1f} s; "
                     + ("it predicted its own executed steps exactly (the gait step is the same rigid motion from "
                        "every state)." if exact else "its predictions of its own steps were NOT exact (see "
                        "control/control.json)." if exact is False else "not run to the end."))
    for name, failure in (c.get("failures") or {}).items():
        lines.append(f"- ⚠ `{name}` stopped early: {failure[:300]}")
    if c.get("resumed"):
        lines.append(f"- Kept from a previous run of this folder: {', '.join(c['resumed'])}.")
    for check in (c.get("checks") or {}).values():
        lines.append(f"- {'✅' if check['passed'] else '❌'} {check['text']}")
    lines += [f"- Files: `{Path(c['folder']).name}/` (control.md, control.csv, control.json, path.png, "
              f"trajectories/). The stage's worker ran {_duration(c['wall_s'])} beside the convergence study; the "
              "wall-time table's `control` row is the wait for it after that study.", ""]
    return lines


def _measurement_text(m):
    if not m:
        return "off"
    return (f"sensor {m['sensor_position_mm']:g} mm / {m['sensor_angle_deg']:g}°, actuation {m['actuation_mm']:g} mm, "
            f"backlash {m['backlash_mm']:g} mm, history {m['history']:g}, seed {m['seed']}")


def _regime_lines(s):
    """The regimes side by side: each DL model's error over the best baseline, per row."""
    from .table import ratios_to_best

    regimes = s.get("regimes", {})
    if not regimes:
        return []
    columns = []   # (header, regime, model, reference)
    for regime in regimes:
        columns.append((f"{regime}: DL / best", regime, "DL", None))
        columns.append((f"{regime}: DL_rls / best", regime, "DL_rls", None))
        if regime == "clean":
            columns.append(("clean: DL_rls / ridge_rbf", regime, "DL_rls", ["ridge_rbf"]))
    values = {}
    for header, regime, model, ref in columns:
        for r in ratios_to_best(regimes[regime]["table1"], model, ref):
            values[(header, r["trajectory"], r["state"])] = (r["ratio"], r["best"])
    columns = [c for c in columns if any(k[0] == c[0] for k in values)]
    if not columns:
        return []
    lines = ["## DL against the best baseline: clean and realistic data side by side", "",
             "Each cell: the DL model's error E over the best of the paper's five baselines in that row "
             "(its name in brackets), or over ridge-on-RBF (the least-squares limit of DL's own features). "
             "1 = as good as the best; the checks above fail above their configured factor.", "",
             "| Test trajectory | State | " + " | ".join(c[0] for c in columns) + " |",
             "|---|---|" + "---:|" * len(columns)]
    rows = [(r["trajectory"], r["state"]) for r in next(iter(regimes.values()))["table1"]]
    for traj, state in rows:
        cells = []
        for header, *_ in columns:
            v = values.get((header, traj, state))
            cells.append("" if v is None else f"{v[0]:.3g} ({v[1]})" if header.endswith("best") else f"{v[0]:.3g}")
        lines.append(f"| {traj} | {state} | " + " | ".join(cells) + " |")
    lines.append("")
    for regime, r in regimes.items():
        t = r.get("training_improved")
        if t:
            lines.append(f"- {regime}: improved DL on {t['nodes']} nodes, η = {t['eta']:.3g} and ridge = {t['ridge']:g} "
                         f"chosen on held-out steps ({len(t['validation'])} candidates), trained in {t['wall_s']:.1f} s; "
                         f"faithful DL trained in {r['training']['wall_s']:.1f} s.")
    lines.append("")
    return lines


def _robot_text(robot, model=None):
    """The robot in a phrase: what it is (floor, contact mode, gravity), its target mesh size and mode."""
    if robot.get("factory") == "fake":
        return "analytic stand-in, no FEM"
    text = f"~{robot.get('target_tets')} tetrahedra, {robot.get('mode')}"
    if not model:
        return text
    if model.get("floor"):
        where = f"on the floor z = 0, contact mode `{model['contact_mode']}`"
    elif model.get("floor") is False:
        where = "no floor"
    else:
        where = str(model.get("model"))
    gravity = {True: "gravity on", False: "no gravity"}.get(model.get("gravity"), "gravity unknown")
    return f"{where}, {gravity}, {text}"   # the mesh that ran follows (the sidecars' record)


def _mesh_text(out):
    """Which mesh(es) the trajectories ran on, from the ``mesh`` field of their JSON sidecars."""
    meshes = {}
    for sidecar in sorted(Path(out).glob("data/*/*.json")):
        try:
            m = json.loads(sidecar.read_text()).get("mesh")
        except (OSError, ValueError):
            continue
        if m:
            meshes[m["sha256"]] = m
    return "".join(f"; mesh {('`' + m['file'] + '` ') if m.get('file') else ''}({m['source']}, {m['n_tets']:,} tets, "
                   f"sha256 {m['sha256'][:12]}…, tetgen {(m.get('versions') or {}).get('tetgen', '?')})"
                   for m in meshes.values())


def _duration(seconds):
    seconds = float(seconds)
    if seconds < 120:
        return f"{seconds:.1f} s"
    return f"{int(seconds // 60)} min {seconds % 60:.0f} s"


def _jsonable(value):
    import math

    import numpy as np

    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    return value
