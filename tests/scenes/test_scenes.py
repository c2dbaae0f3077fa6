"""The shipped scene scripts run as a user runs them and write what they promise."""
from pathlib import Path

import numpy as np
import pytest

from _scene_loader import SCENES, load



def test_inchworm_walk_writes_states_series_and_pictures(tmp_path):
    from learning.data import read_trajectory
    summary = load("inchworm_walk").run(tmp_path, steps=3)
    for name in ("states.csv", "states.json", "walk.pvd", "path.png", "states.png", "walk.gif", "pulled.png"):
        assert (tmp_path / name).is_file() and (tmp_path / name).stat().st_size > 0, name
    traj = read_trajectory(tmp_path / "states.csv")
    assert traj.n_steps == 3
    assert np.all(np.diff(traj.states[:, 0]) > 5.0), "equal 20 mm pulls walk forward several mm per step"
    assert summary["final_y1_mm"] == pytest.approx(traj.states[-1, 0], abs=1e-3)
    assert len(list(tmp_path.glob("walk_??????.vtu"))) == 1 + 3 * 4  # rest + four phases per step
    from softsim.io import read_run_folder
    run = read_run_folder(tmp_path)
    assert run.times["walk"] == [0.0] + [k / 4 for k in range(1, 13)] and run.kind == "static"
    pull = run.series["walk"][2]                                      # step 1's pull: the cables under tension
    assert pull["cables"].field_data["cable_names"].tolist() == ["left_cable", "right_cable"]
    assert np.all(pull["cables"].cell_data["tension_N"][0] > 0)
    assert np.all(run.series["walk"][4]["cables"].cell_data["tension_N"][0] == 0)   # released


def test_finger_scene_bends_and_reports_tension(tmp_path):
    summary = load("finger").run(tmp_path, steps=2)
    table = np.loadtxt(tmp_path / "finger_pull.csv", delimiter=",", skiprows=1)
    assert table.shape == (2, 6)
    iterations = [line.split(",")[-1] for line in (tmp_path / "finger_pull.csv").read_text().splitlines()[1:]]
    assert all(count.isdigit() and int(count) > 0 for count in iterations), iterations  # not 9.000000000000000000e+00
    assert np.all(np.diff(table[:, 2]) > 0) and np.all(np.diff(table[:, 4]) > 0)
    assert summary["final_tension_N"] > 0 and (tmp_path / "finger.pvd").is_file()
    from softsim.io import read_run_folder
    run = read_run_folder(tmp_path)
    assert run.times == {"finger": [0.0, 0.5, 1.0]} and list(run.series["finger"][-1]) == ["body", "cables"]
    assert run.series["finger"][-1]["cables"].cell_data["tension_N"][0] == pytest.approx(table[-1, 4])


FINGER_FROM_ELSEWHERE = """
import os, sys
from pathlib import Path

forbidden = str(Path(sys.argv[1]).resolve())          # the checkout's ../shared: a pip user has none
def audit(event, args):
    if event in ("open", "os.listdir", "os.scandir") and args and isinstance(args[0], (str, bytes, os.PathLike)):
        path = os.fsdecode(args[0])
        if os.path.abspath(path).startswith(forbidden):
            raise RuntimeError(f"read {path} outside the package")
sys.addaudithook(audit)
from softsim.cli import main
sys.exit(main(["run", "finger.py", "--out", "out", "--steps", "2", "--quiet"]))
"""


def test_finger_scene_runs_from_the_installed_package_alone(tmp_path):
    """`softsim run finger.py` from another folder, without SOFTSIM_SOFTROBOTS_ASSETS and with
    every read of the checkout's ../shared refused: the assets come from the package."""
    import os
    import shutil
    import subprocess
    import sys

    shutil.copy(SCENES / "finger.py", tmp_path / "finger.py")
    env = {k: v for k, v in os.environ.items() if k != "SOFTSIM_SOFTROBOTS_ASSETS"}
    env["SOFTSIM_CACHE_DIR"] = str(tmp_path / "cache")
    shared = SCENES.parents[1] / "shared"
    proc = subprocess.run([sys.executable, "-c", FINGER_FROM_ELSEWHERE, str(shared)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    table = np.loadtxt(tmp_path / "out" / "finger_pull.csv", delimiter=",", skiprows=1)
    assert table.shape == (2, 6) and np.all(np.diff(table[:, 4]) > 0)
