"""``kill -9`` during ``softsim control``: the rerun into the same folder keeps the oracle's
simulated steps and every finished planner, simulates only the rest, and ends with the files of an
uninterrupted run, byte for byte.

The fake robot sleeps 20 ms a step (``step_delay_s``) so that the run can be killed while the DL
planner is part-way along the path."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from learning.data import Trajectory, write_trajectory

from softsim.apps.control.plant import RobotPlant
from softsim.apps.experiment.robots import make_robot
from softsim.cli import main

CONFIG = "[experiment]\nbase = 'quick'\n[robot]\nfactory = 'fake'\nparams = {step_delay_s = 0.02}\n[comparison]\nenabled = false\n"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A config of the slowed fake robot, two random-input trajectories of it and a DL model (2 passes)."""
    from learning.normalization import fit_state_normalizer

    from softsim.apps.experiment.config import load_config
    from softsim.apps.experiment.train import make_dl_estimator, save_model, training_pairs

    root = tmp_path_factory.mktemp("control_kill")
    (root / "slow.toml").write_text(CONFIG)
    plant = RobotPlant({"factory": "fake"}, make_robot)
    rng = np.random.default_rng(0)
    trajectories = {}
    for name in ("a", "b"):
        inputs = rng.uniform(0.0, 30.0, (120, 2))
        trajectories[name] = Trajectory(inputs, np.array([plant.reset([0.0, 0.0, 0.0])] +
                                                         [plant.step(u) for u in inputs]))
        write_trajectory(trajectories[name], root / "data" / f"{name}.csv")
    estimator = make_dl_estimator(load_config("quick").replace(learning={"passes": 2})).set_params(backend="numpy")
    state_normalizer = fit_state_normalizer(list(trajectories.values()))
    estimator.fit_trajectories(training_pairs(trajectories.values(), state_normalizer))
    save_model(estimator.to_model(state_normalizer), root / "model.npz")
    return root


def _args(study, out):
    return ["control", "--model", str(study / "model.npz"), "--path", "line", "--length", "120", "--spacing", "5",
            "--config", str(study / "slow.toml"), "--train", str(study / "data"), "--baselines", "tree",
            "--grid", "4", "--samples", "4", "--horizon", "1", "--out", str(out)]


def _summary(out):
    try:
        return json.loads((Path(out) / "control.json").read_text())
    except (OSError, ValueError):   # not written yet
        return {}


def _dl_rows(out):
    path = Path(out) / "trajectories" / "DL.csv"
    return len(path.read_text().splitlines()) - 1 if path.is_file() else 0


def _wait_for(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.01)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _scores(summary):
    return [{k: v for k, v in r.items() if k not in ("plan_ms", "robot_s")} for r in summary["rows"]]


def _trajectory_files(out):
    return {p.name: p.read_bytes() for p in sorted((Path(out) / "trajectories").iterdir())}


def test_a_control_run_killed_mid_planner_resumes_with_the_oracle_table_and_ends_byte_identical(
        study, tmp_path, monkeypatch, capsys):
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "softsim.cli", *_args(study, killed)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:   # kill -9 once the oracle has finished and DL has taken a few of its 24 steps
        _wait_for(lambda: "oracle" in _summary(killed).get("runs", {}) and _dl_rows(killed) >= 3, 300,
                  "the oracle's run and DL's first steps")
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    interrupted = _summary(killed)
    assert interrupted["status"] == "running" and "DL" not in interrupted["runs"], "killed too late to test resuming"
    table = killed / "oracle_table.npz"
    table_before = (table.read_bytes(), table.stat().st_mtime_ns)

    simulated = []
    step = RobotPlant.step
    monkeypatch.setattr(RobotPlant, "step", lambda self, u: simulated.append(1) or step(self, u))
    capsys.readouterr()
    assert main(_args(study, killed)) == 0
    log = capsys.readouterr().err
    assert "simulated candidate steps kept from the previous run" in log and "oracle: kept from the previous run" in log
    resumed = _summary(killed)
    assert resumed["resumed"] == ["oracle"] and resumed["status"] == "done"
    assert len(simulated) == 2 * resumed["steps"]          # DL and tree: no oracle table, no oracle run again
    assert (table.read_bytes(), table.stat().st_mtime_ns) == table_before

    whole = tmp_path / "whole"
    assert main(_args(study, whole)) == 0
    capsys.readouterr()
    assert _trajectory_files(killed) == _trajectory_files(whole)
    assert (killed / "reference.csv").read_bytes() == (whole / "reference.csv").read_bytes()
    with np.load(table) as a, np.load(whole / "oracle_table.npz") as b:
        assert a.files == b.files and all(np.array_equal(a[k], b[k]) for k in a.files)
    assert _scores(resumed) == _scores(_summary(whole))
    # a finished folder reruns nothing
    simulated.clear()
    assert main(_args(study, killed)) == 0
    assert simulated == [] and _summary(killed)["resumed"] == ["oracle", "DL", "tree"]
    assert _trajectory_files(killed) == _trajectory_files(whole)


def test_another_model_in_the_same_folder_runs_everything_again(study, tmp_path, monkeypatch, capsys):
    from learning.model import load_model

    from softsim.apps.experiment.train import save_model

    out = tmp_path / "ctl"
    assert main(_args(study, out)) == 0
    other = tmp_path / "other"
    (other / "data").mkdir(parents=True)
    (other / "slow.toml").write_text(CONFIG)
    for f in (study / "data").iterdir():
        (other / "data" / f.name).write_bytes(f.read_bytes())
    model = load_model(study / "model.npz")
    model.weights = model.weights * 1.01
    save_model(model, other / "model.npz")
    capsys.readouterr()
    assert main(_args(other, out)) == 0
    assert _summary(out)["resumed"] == []
    assert "kept from the previous run" not in capsys.readouterr().err
