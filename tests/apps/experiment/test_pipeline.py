"""``softsim experiment`` end to end on a tiny configuration with the analytic fake robot."""
import csv
import json
import re

import numpy as np
import pytest

from softsim.cli import main
from softsim.apps.experiment.table import TABLE_COLUMNS

TINY = """
[experiment]
base = "quick"
name = "tiny"
seed = 5
[robot]
factory = "fake"
[collection]
train_random = 1
train_map_tracking = 1
train_steps = 80
test_steps = [15, 30]
chunk_steps = 10
workers = 2
progress = false
[learning]
lattice_spacing = 0.3
passes = 5
improved_lattice_spacing = 0.3
improved_eta_factors = [1.0, 1.5]
improved_ridges = [0.01, 0.1]
[evaluation]
baselines = ["tree", "svr_linear", "ridge_rbf"]
[figures]
dpi = 40
[control]
steps = 6
grid = 4
samples = 4
[comparison]
enabled = true
factory = "fake"
params = {turn_gain = 0.5}
train_random = 1
train_steps = 40
test_steps = [15]
"""


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("experiment")
    config = root / "tiny.toml"
    config.write_text(TINY)
    assert main(["experiment", "--config", str(config), "--out", str(root / "out")]) == 0
    return root / "out", config


def test_output_folder_holds_data_model_tables_figures_and_report(tiny_run):
    out, _ = tiny_run
    for name in ("config.toml", "model.npz", "model_rls.npz", "model_realistic.npz", "model_realistic_rls.npz",
                 "table1.csv", "table1.md", "table1_physical.csv", "table1_physical.md", "table1_realistic.csv",
                 "table1_realistic_physical.md", "report.md", "summary.json"):
        assert (out / name).is_file(), name
    assert sorted(p.name for p in (out / "data" / "train").iterdir()) == [
        "train-map-1.csv", "train-map-1.json", "train-random-1.csv", "train-random-1.json"]
    assert sorted(p.name for p in (out / "data" / "test").glob("*.csv")) == ["test-1.csv", "test-2.csv"]
    for fig in ("excitation_theta0.png", "increments_shortest_test.png", "rollout.png", "paths.png",
                "convergence.png", "convergence_realistic.png", "coverage_curves.png"):
        assert (out / "figures" / fig).stat().st_size > 1000, fig


def test_table1_has_the_paper_layout(tiny_run):
    out, _ = tiny_run
    with open(out / "table1.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == TABLE_COLUMNS
        rows = list(reader)
    assert [(r["trajectory"], r["steps"], r["state"]) for r in rows] == [
        ("test-1", "15", "theta"), ("test-1", "15", "y1"), ("test-1", "15", "y2"),
        ("test-2", "30", "theta"), ("test-2", "30", "y1"), ("test-2", "30", "y2")]
    for r in rows:
        assert all(float(r[m]) >= 0 for m in ("DL", "DL_rls", "tree", "svr_linear", "ridge_rbf"))
        assert r["gpr"] == r["svr_rbf"] == r["tree_ensemble"] == ""  # not run: empty cells
    md_rows = [line for line in (out / "table1.md").read_text().splitlines() if line.startswith("| test") or
               line.startswith("|  |")]
    assert len(md_rows) == 6 and all(line.count("**") == 2 for line in md_rows)


def test_report_embeds_existing_figures_and_states_settings_seeds_versions_times(tiny_run):
    out, _ = tiny_run
    report = (out / "report.md").read_text()
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    assert len(images) == 8 and all((out / path).is_file() for path in images)
    for fragment in ("Wall time per stage", "| collect |", "| train |", "| evaluate |", "| control |", "seed", "1006",
                     "numpy", "taichi", "Table I", "lattice_spacing = 0.3"):
        assert fragment in report, fragment


def test_summary_json_has_the_key_figures(tiny_run):
    out, _ = tiny_run
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["wall_s"]) == {"collect", "train", "evaluate", "figures", "convergence", "control", "comparison",
                                  "report"}
    assert set(summary["coverage"]) == {"train-random-1", "train-map-1", "test-1", "test-2"}
    assert all(0 <= c["slice"] <= 1 for c in summary["coverage"].values())
    assert len(summary["table1"]) == 6 and summary["seed"] == 5
    model = summary["robot_model"]                      # which robot ran (the report's first line too)
    assert model["factory"] == summary["robot"]["factory"] == "fake" and model["mesh_tets"] == []
    assert set(summary["checks"]) == {"coverage", "dl_clean", "dl_rls_clean", "dl_rls_vs_ridge_clean",
                                      "dl_realistic", "dl_rls_realistic", "control_dl", "control_dl_rls"}
    assert set(summary["regimes"]) == {"clean", "realistic"}
    for check in summary["checks"].values():   # a ratio check passes exactly when every ratio is within its factor
        if "ratios" in check:
            assert check["passed"] == (max(check["ratios"]) <= check["factor"])
            assert f"limit {check['factor']:g}x" in check["text"]


def test_the_clean_regime_is_trained_on_the_truth_and_the_realistic_on_the_measured_record(tiny_run):
    from learning.data import read_trajectory

    out, _ = tiny_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["measurement"]["sensor_position_mm"] == 0.5
    path = out / "data" / "test" / "test-1.csv"
    truth, measured = read_trajectory(path, view="truth"), read_trajectory(path)
    assert 0.2 < float(np.std(measured.states[:, 0] - truth.states[:, 0])) < 1.0
    clean = {(r["trajectory"], r["state"]): r for r in summary["regimes"]["clean"]["table1"]}
    noisy = {(r["trajectory"], r["state"]): r for r in summary["regimes"]["realistic"]["table1"]}
    assert clean.keys() == noisy.keys()
    # the noise floor: every model is worse on measured data than on the truth
    assert all(noisy[k]["tree"] > clean[k]["tree"] for k in clean)
    report = (out / "report.md").read_text()
    assert "clean and realistic data side by side" in report and "Table I — realistic data" in report


def test_rerun_resumes_nothing_and_reproduces_the_table(tiny_run, tmp_path):
    out, config = tiny_run
    before = (out / "table1.csv").read_bytes()
    assert main(["experiment", "--config", str(config), "--out", str(out)]) == 0
    assert (out / "table1.csv").read_bytes() == before
    collection = json.loads((out / "summary.json").read_text())["collection_timing"]
    assert all(t["skipped"] for t in collection["trajectories"])
    control = json.loads((out / "summary.json").read_text())["control"]
    assert control["resumed"] == ["oracle", "DL", "DL_rls", control["baseline"]["name"]]   # nothing simulated again


def test_train_and_evaluate_commands_work_on_the_csv_files(tiny_run, tmp_path, capsys):
    out, config = tiny_run
    model = tmp_path / "model.npz"
    assert main(["train", "--data", str(out / "data" / "train"), "--out", str(model), "--config", str(config),
                 "--view", "truth"]) == 0
    assert json.loads(capsys.readouterr().out)["trajectories"] == {"train-map-1": 80, "train-random-1": 80}
    assert main(["evaluate", "--train", str(out / "data" / "train"), "--test", str(out / "data" / "test" / "test-1.csv"),
                 "--model", str(model), "--out", str(tmp_path / "eval"), "--config", str(config),
                 "--baselines", "tree", "--view", "truth"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "eval" / "table1.csv")))
    assert len(rows) == 3 and all(r["DL"] and r["tree"] and not r["ridge_rbf"] for r in rows)
    # the same model gives the same DL errors as in the experiment
    exp_rows = [r for r in csv.DictReader(open(out / "table1.csv")) if r["trajectory"] == "test-1"]
    assert [r["DL"] for r in rows] == [r["DL"] for r in exp_rows]


def test_evaluate_rejects_unknown_baselines(tiny_run, tmp_path, capsys):
    out, config = tiny_run
    code = main(["evaluate", "--train", str(out / "data" / "train"), "--test", str(out / "data" / "test"),
                 "--out", str(tmp_path), "--config", str(config), "--baselines", "tree,forest"])
    assert code == 2 and "valid baselines" in capsys.readouterr().err


def _snapshot(root):
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None, p.stat().st_mtime_ns)
            for p in sorted(root.rglob("*"))}


def test_a_run_folder_of_another_configuration_is_refused_before_anything_is_written(tiny_run, tmp_path, capsys):
    out, config = tiny_run
    other = tmp_path / "other.toml"
    other.write_text(config.read_text().replace("passes = 5", "passes = 6"))
    before = _snapshot(out)
    assert main(["experiment", "--config", str(other), "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "holds a run with another configuration ([learning] passes: 5 -> 6)" in lines[0]
    assert _snapshot(out) == before  # config.toml included


def test_execution_settings_may_change_between_runs_of_one_folder(tiny_run):
    from softsim.apps.experiment.config import load_config
    from softsim.apps.experiment.pipeline import check_run_folder

    out, config = tiny_run
    before = (out / "config.toml").read_text()
    changed = load_config(config).replace(collection={"workers": 1, "progress": True, "chunk_steps": 7})
    check_run_folder(changed, out)  # raises (ConfigError) if the folder is refused
    assert (out / "config.toml").read_text() == before  # the check writes nothing
    with pytest.raises(Exception, match="another configuration"):
        check_run_folder(load_config(config).replace(learning={"passes": 9}), out)


def test_every_file_of_a_run_has_the_mode_open_gives(tiny_run):
    import stat

    from softsim.io.atomic import default_file_mode

    out, _ = tiny_run
    modes = {str(p.relative_to(out)): oct(stat.S_IMODE(p.stat().st_mode)) for p in out.rglob("*") if p.is_file()}
    assert "model.npz" in modes and "data/train/train-map-1.csv" in modes
    assert modes == {name: oct(default_file_mode()) for name in modes}
    assert not [p for p in out.rglob("*.lock")] and not [p for p in out.rglob(".*.tmp")]


def test_convergence_study_and_coverage_curves_are_in_the_summary(tiny_run):
    out, _ = tiny_run
    summary = json.loads((out / "summary.json").read_text())
    study = summary["convergence"]["clean"]
    assert study["passes"]["passes"] == [1, 2, 5]            # up to [learning] passes = 5
    assert set(study["limits"]) == {"rls_same_lattice", "ridge_rbf", "DL_rls"}
    # the RLS identifier on DL's own lattice is its least-squares limit: ridge on the same features
    rls, ridge = study["limits"]["rls_same_lattice"]["E"]["mean"], study["limits"]["ridge_rbf"]["E"]["mean"]
    assert abs(rls - ridge) <= 0.05 * ridge
    assert len(study["length"]["steps"]) == len(study["length"]["DL"]) >= 3
    curves = summary["coverage_curves"]
    assert set(curves) == {"train-random-1", "train-map-1"}
    for c in curves.values():
        assert c["steps"][0] == 0 and c["steps"][-1] == 80 and c["slice"][0] == 0.0
        assert all(a <= b for a, b in zip(c["slice"], c["slice"][1:]))   # coverage never decreases
    assert curves["train-map-1"]["slice"][-1] == summary["coverage"]["train-map-1"]["slice"]


def test_the_report_carries_the_control_table_with_dl_the_best_baseline_and_the_oracle(tiny_run):
    from softsim.apps.experiment.table import PAPER_BASELINES

    out, _ = tiny_run
    summary = json.loads((out / "summary.json").read_text())
    control = summary["control"]
    # the best baseline: the lowest geometric-mean E over the clean Table I among the paper's ones run here
    ran = [b for b in PAPER_BASELINES if b in summary["table1"][0]]
    gm = {b: float(np.exp(np.mean(np.log([r[b] for r in summary["table1"]])))) for b in ran}
    assert control["baseline"]["name"] == min(gm, key=gm.get) and set(control["baseline"]["geometric_mean_E"]) == set(ran)
    rows = {r["planner"]: r for r in control["rows"]}
    assert list(rows) == ["oracle", "DL", "DL_rls", control["baseline"]["name"]]
    assert all(r["steps"] == 6 for r in rows.values())
    check = summary["checks"]["control_dl"]
    assert check["ratio"] == pytest.approx(rows["DL"]["position_rms_mm"] / rows["oracle"]["position_rms_mm"])
    assert check["passed"] == (check["ratio"] <= 2.0) and "x the oracle's" in check["text"]
    assert "control_dl_rls" in summary["checks"]
    report = (out / "report.md").read_text()
    assert "## Closed-loop control with the learned models" in report and "| × oracle |" in report
    assert check["text"] in report and "](control/path.png)" in report and (out / "control" / "path.png").is_file()
    assert (out / "control" / "trajectories" / "DL.csv").is_file()


def test_every_model_records_the_view_of_the_data_it_was_trained_on(tiny_run):
    from learning.model import load_model

    out, _ = tiny_run
    views = {name: load_model(out / f"{name}.npz").settings.get("view")
             for name in ("model", "model_rls", "model_realistic", "model_realistic_rls")}
    assert views == {"model": "truth", "model_rls": "truth", "model_realistic": "measured",
                     "model_realistic_rls": "measured"}


def _column(path, model):
    with open(path, newline="") as fh:
        return {(r["trajectory"], r["state"]): r[model] for r in csv.DictReader(fh)}


def test_evaluate_scores_the_improved_dl_trained_as_the_experiment_trains_it(tiny_run, tmp_path, capsys):
    out, config = tiny_run
    common = ["evaluate", "--train", str(out / "data" / "train"), "--test", str(out / "data" / "test"),
              "--model", str(out / "model.npz"), "--config", str(config), "--baselines", "tree", "--view", "truth"]
    experiment = {k: float(v) for k, v in _column(out / "table1.csv", "DL_rls").items()}
    assert main([*common, "--out", str(tmp_path / "trained")]) == 0
    trained = _column(tmp_path / "trained" / "table1.csv", "DL_rls")
    assert trained.keys() == experiment.keys() and all(trained.values())
    assert {k: float(v) for k, v in trained.items()} == pytest.approx(experiment, rel=1e-9)
    record = json.loads((tmp_path / "trained" / "evaluation.json").read_text())["improved"]
    assert record["source"] == "trained on --train" and record["ridge"] > 0 and record["eta"] > 0
    # a trained improved model is scored as given
    assert main([*common, "--improved-model", str(out / "model_rls.npz"), "--out", str(tmp_path / "given")]) == 0
    given = {k: float(v) for k, v in _column(tmp_path / "given" / "table1.csv", "DL_rls").items()}
    assert given == pytest.approx(experiment, rel=1e-12)
    assert main([*common, "--no-improved", "--out", str(tmp_path / "none")]) == 0
    assert not any(_column(tmp_path / "none" / "table1.csv", "DL_rls").values())
    capsys.readouterr()
    assert main([*common, "--no-improved", "--improved-model", str(out / "model_rls.npz"),
                 "--out", str(tmp_path / "both")]) == 2
    assert "contradict" in capsys.readouterr().err
    assert main([*common, "--improved-model", str(tmp_path / "nope.npz"), "--out", str(tmp_path / "nope")]) == 2
    assert "--improved-model" in capsys.readouterr().err and not (tmp_path / "nope").exists()


def test_the_report_puts_the_comparison_robot_beside_the_main_one(tiny_run):
    out, _ = tiny_run
    summary = json.loads((out / "summary.json").read_text())
    comparison = summary["comparison"]
    assert comparison["robot"]["params"] == {"turn_gain": 0.5}
    assert (out / "comparison" / "report.md").exists() and (out / "comparison" / "motion.json").exists()
    # one step from rest at each fixed pull, on both robots: equal pulls walk straight on both,
    # and the comparison robot (half the turn gain) turns half as much at unequal pulls
    main_rows, other_rows = comparison["motion"]["main"], comparison["motion"]["comparison"]
    assert len(main_rows) == len(other_rows) == 5
    for a, b in zip(main_rows, other_rows):
        assert (a["l1_mm"], a["l2_mm"]) == (b["l1_mm"], b["l2_mm"])
        if a["l1_mm"] == a["l2_mm"]:
            assert abs(a["dtheta_deg"]) < 1e-9 and abs(b["dtheta_deg"]) < 1e-9
        else:
            assert b["dtheta_deg"] == pytest.approx(0.5 * a["dtheta_deg"], rel=1e-6)
    # its trajectories are the main plan's first ones: same names, seeds, inputs
    assert [t["name"] for t in comparison["trajectories"]] == ["train-random-1", "test-1"]
    main_inputs = np.loadtxt(out / "data" / "test" / "test-1.csv", delimiter=",", skiprows=1, usecols=(1, 2),
                             max_rows=15)
    other_inputs = np.loadtxt(out / "comparison" / "data" / "test" / "test-1.csv", delimiter=",", skiprows=1,
                              usecols=(1, 2), max_rows=15)
    np.testing.assert_array_equal(main_inputs, other_inputs)   # the commanded inputs
    report = (out / "report.md").read_text()
    assert "## What the robot model changes: `fake` (main) beside `fake` (comparison)" in report
    assert re.search(r"\| test-1 \(15\) \| y1 \| [0-9.e-]+ \| [0-9.e-]+ \|", report), report


def test_a_comparison_with_the_main_robot_itself_is_refused():
    from softsim.apps.experiment.config import load_config
    from softsim.errors import ConfigError

    with pytest.raises(ConfigError, match=r"\[comparison\] names the main robot"):
        load_config("quick").replace(robot={"factory": "fake"}, comparison={"enabled": True, "factory": "fake"})
