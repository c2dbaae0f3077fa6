"""``softsim control`` end to end on the fake robot: a DL model trained on the fake robot's data,
a baseline fitted on the same data (the regression tree: GPR's fit takes minutes on a loaded
2-core machine) and the oracle, each tracking a path closed loop."""
import json

import numpy as np
import pytest
from learning.data import Trajectory, read_trajectory, write_trajectory

from softsim.apps.experiment.robots import make_robot
from softsim.apps.control.plant import RobotPlant
from softsim.cli import main


@pytest.fixture(scope="module")
def fake_study(tmp_path_factory):
    """Random-input trajectories of the fake robot and a DL model trained on them (2 passes)."""
    from learning.normalization import fit_state_normalizer

    from softsim.apps.experiment.config import load_config
    from softsim.apps.experiment.train import make_dl_estimator, save_model, training_pairs

    root = tmp_path_factory.mktemp("fake_study")
    plant = RobotPlant({"factory": "fake"}, make_robot)
    rng = np.random.default_rng(0)
    trajectories = {}
    for name in ("a", "b"):
        inputs = rng.uniform(0.0, 30.0, (150, 2))
        states = [plant.reset([0.0, 0.0, 0.0])]
        states += [plant.step(u) for u in inputs]
        trajectories[name] = Trajectory(inputs, np.array(states))
        write_trajectory(trajectories[name], root / "data" / f"{name}.csv")
    # what softsim train does (train_dl), with the NumPy recursion: no Taichi kernel to compile
    estimator = make_dl_estimator(load_config("quick").replace(learning={"passes": 2})).set_params(backend="numpy")
    state_normalizer = fit_state_normalizer(list(trajectories.values()))
    estimator.fit_trajectories(training_pairs(trajectories.values(), state_normalizer))
    save_model(estimator.to_model(state_normalizer), root / "model.npz")
    return root


def test_control_tracks_a_line_with_dl_a_baseline_and_the_oracle_and_writes_its_files(fake_study, tmp_path, capsys):
    out = tmp_path / "ctl"
    rc = main(["control", "--model", str(fake_study / "model.npz"), "--path", "line", "--length", "30",
               "--spacing", "5", "--robot", "fake", "--train", str(fake_study / "data"), "--baselines", "tree", "--grid", "6",
               "--samples", "10", "--horizon", "2", "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "| oracle | 6 |" in printed and "| DL | 6 |" in printed and "| tree | 6 |" in printed
    for name in ("control.md", "control.csv", "control.json", "path.png", "reference.csv"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "control.json").read_text())
    assert summary["status"] == "done" and summary["candidates"] == 46 and summary["steps"] == 6
    rows = {r["planner"]: r for r in summary["rows"]}
    assert list(rows) == ["oracle", "DL", "tree"]
    assert rows["oracle"]["vs_oracle"] == 1.0
    assert rows["oracle"]["prediction_rms_mm"] < 1e-9   # the oracle predicts what the robot does
    assert summary["oracle"]["simulated_steps"] == 46 and summary["oracle"]["exact"] is True
    for name in rows:
        assert rows[name]["vs_oracle"] == pytest.approx(rows[name]["position_rms_mm"] / rows["oracle"]["position_rms_mm"])
    assert summary["target"]["factor"] == 2.0 and isinstance(summary["target"]["met"], bool)
    # the executed trajectories are trajectory files: replaying their inputs on the robot gives their states
    plant = RobotPlant({"factory": "fake"}, make_robot)
    for name in rows:
        traj = read_trajectory(out / "trajectories" / f"{name}.csv")
        assert traj.n_steps == 6
        replay = [plant.reset(traj.states[0])] + [plant.step(u) for u in traj.inputs]
        np.testing.assert_allclose(replay, traj.states, atol=1e-9)
    header = (out / "control.csv").read_text().splitlines()[0]
    assert header.startswith("planner,steps,position_rms_mm")
    assert (out / "reference.csv").read_text().splitlines()[0] == "step,y1_mm,y2_mm,heading_deg"


def test_control_follows_a_points_file_without_oracle_or_baselines(fake_study, tmp_path, capsys):
    points = tmp_path / "zigzag.csv"
    points.write_text("y1_mm,y2_mm\n0,0\n12,0\n12,8\n")
    out = tmp_path / "ctl"
    rc = main(["control", "--model", str(fake_study / "model.npz"), "--path", str(points), "--spacing", "4",
               "--robot", "fake", "--grid", "4", "--samples", "0", "--horizon", "1", "--no-oracle",
               "--out", str(out)])
    assert rc == 0
    summary = json.loads((out / "control.json").read_text())
    assert [r["planner"] for r in summary["rows"]] == ["DL"] and summary["oracle"] is None
    assert summary["reference"]["name"] == "zigzag" and summary["steps"] == 5
    assert summary["rows"][0]["vs_oracle"] is None and summary["target"] is None


@pytest.fixture(scope="module")
def measured_study(fake_study, tmp_path_factory):
    """The fake study's trajectories as a measured collection (the truth plus 2 mm / 2 deg of sensor
    noise, and the truth in its columns) and the DL model marked as trained on the truth (what
    ``train_dl`` records of files read with ``view="truth"``)."""
    from learning.data import format_csv
    from learning.model import load_model

    from softsim.apps.experiment.train import save_model

    root = tmp_path_factory.mktemp("measured_study")
    rng = np.random.default_rng(1)
    for name in ("a", "b"):
        truth = read_trajectory(fake_study / "data" / f"{name}.csv")
        measured = Trajectory(truth.inputs, truth.states + rng.normal(0.0, 2.0, truth.states.shape))
        (root / "data").mkdir(exist_ok=True)
        (root / "data" / f"{name}.csv").write_text(format_csv(measured, truth))
    model = load_model(fake_study / "model.npz")
    model.settings["view"] = "truth"
    save_model(model, root / "model.npz")
    return root


def _control_rows(study, out, *extra):
    assert main(["control", "--model", str(study / "model.npz"), "--path", "line", "--length", "30",
                 "--spacing", "5", "--robot", "fake", "--train", str(study / "data"), "--baselines", "tree",
                 "--grid", "6", "--samples", "10", "--no-oracle", "--out", str(out), *extra]) == 0
    summary = json.loads((out / "control.json").read_text())
    rows = {r["planner"]: {k: v for k, v in r.items() if k not in ("plan_ms", "robot_s")} for r in summary["rows"]}
    return summary, rows


def test_control_fits_the_baselines_on_the_view_of_the_data_the_model_was_trained_on(measured_study, tmp_path, capsys):
    default, rows = _control_rows(measured_study, tmp_path / "default")
    assert default["record"]["train_view"] == "truth"
    _, truth_rows = _control_rows(measured_study, tmp_path / "truth", "--view", "truth")
    measured, measured_rows = _control_rows(measured_study, tmp_path / "measured", "--view", "measured")
    assert measured["record"]["train_view"] == "measured"
    assert rows == truth_rows                               # the tree fitted on the truth, as the model
    assert rows["tree"] != measured_rows["tree"] and rows["DL"] == measured_rows["DL"]
    capsys.readouterr()


def test_control_reads_the_measured_record_for_a_model_that_records_no_view(fake_study, measured_study, tmp_path,
                                                                           capsys):
    unmarked = tmp_path / "study"
    (unmarked / "data").mkdir(parents=True)
    for f in (measured_study / "data").iterdir():
        (unmarked / "data" / f.name).write_bytes(f.read_bytes())
    (unmarked / "model.npz").write_bytes((fake_study / "model.npz").read_bytes())
    summary, _ = _control_rows(unmarked, tmp_path / "out")
    assert summary["record"]["train_view"] == "measured"
    capsys.readouterr()
