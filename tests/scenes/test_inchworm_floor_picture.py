"""scenes/inchworm_floor_picture.py runs as a user runs it: both leg modes pull on the floor, no
node goes below it, and the picture, the VTUs and the table are written."""
import numpy as np
import pytest

from _scene_loader import load


@pytest.mark.slow      # two floor gait steps, ~1 min on the shared 2-core machine
def test_the_pull_picture_shows_both_modes_above_the_floor(tmp_path):
    module = load("inchworm_floor_picture")
    module.TARGET_TETS = 600
    summary = module.run(tmp_path)
    assert set(summary["lowest_node_in_pull_mm"]) == {label for _, label in module.MODES}
    assert summary["lowest_node_any_phase_mm"] > 0
    rows = np.genfromtxt(tmp_path / "pull_heights.csv", delimiter=",", skip_header=1)[:, 3:]
    assert rows.shape == (2, 4) and np.all(rows > 0)
    assert np.all(rows[:, 1] < 0.2), "the pulled body is not standing on the floor (lowest node > 0.2 mm)"
    for name in ("inchworm_floor_pull.png", "pull_fixed-box_000000.vtu", "pull_friction_000000.vtu"):
        assert (tmp_path / name).stat().st_size > 1000
    from softsim.io import read_run_folder
    run = read_run_folder(tmp_path)
    assert {name: list(frames[0]) for name, frames in run.series.items()} == {
        "pull_fixed-box": ["body", "cables", "floor"], "pull_friction": ["body", "cables", "floor"]}
    assert all(np.all(f[0]["cables"].cell_data["tension_N"][0] > 0) for f in run.series.values())
