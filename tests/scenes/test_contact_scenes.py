"""The contact scenes (issue 12) run as a user runs them and write what they promise."""

import numpy as np
import pytest

from _scene_loader import load



@pytest.mark.slow
def test_cube_drop_lands_without_passing_through_the_floor(tmp_path):
    summary = load("cube_drop").run(tmp_path, steps=40)
    table = np.loadtxt(tmp_path / "cube_drop.csv", delimiter=",", skiprows=1)
    assert table.shape == (40, 6)
    assert summary["lowest_point_ever_mm"] > 0 and np.all(table[:, 2] > 0)
    assert table[0, 4] == 0.0 and summary["final_contact_force_over_weight"] == pytest.approx(1.0, abs=0.05)
    assert (tmp_path / "cube_drop.pvd").is_file() and (tmp_path / "cube_drop.png").is_file()
    from softsim.io import read_run_folder
    run = read_run_folder(tmp_path)
    assert run.kind == "dynamic" and run.times["cube_drop"][:3] == [0.0, 0.01, 0.02]    # s, written clean
    last = run.series["cube_drop"][-1]
    assert set(last) == {"body", "floor"} and np.allclose(last["floor"].points[:, 2], 0.0)
    assert last["body"].point_data["contact_pressure_Pa"].max() > 0


def test_finger_presses_on_the_block_and_stays_out_of_it(tmp_path):
    summary = load("finger_obstacle").run(tmp_path, steps=2)
    table = np.loadtxt(tmp_path / "finger_obstacle.csv", delimiter=",", skiprows=1)
    assert table.shape == (2, 10)
    assert table[-1, 6] < -0.1, "the block pushes the finger back (−y) at 20 mm"
    assert 0 < summary["smallest_distance_to_block_mm"] < 0.2
    from softsim.io import read_run_folder
    last = read_run_folder(tmp_path).series["finger_obstacle"][-1]
    assert list(last) == ["body", "cables", "obstacles"] and (tmp_path / "finger_obstacle.png").is_file()
    assert last["obstacles"].field_data["obstacle_names"].tolist() == ["block"]
    pressed = last["body"].point_data["contact_pressure_Pa"]
    assert pressed.max() > 0 and np.count_nonzero(pressed) < 0.2 * len(pressed)      # where it touches the block


@pytest.mark.slow
def test_inchworm_floor_compares_the_modes_and_draws_the_pull(tmp_path):
    module = load("inchworm_floor")
    module.INPUTS_MM = ((10.0, 10.0),)
    summary = module.run(tmp_path, steps=1)
    rows = (tmp_path / "modes.csv").read_text().splitlines()[1:]
    assert len(rows) == 3 and (tmp_path / "pull.png").is_file() and (tmp_path / "modes.md").is_file()
    assert summary["lowest_point_in_any_pull_mm"] > 0 > summary["lowest_point_no_floor_mm"]
    assert summary["walk_dy1_mm_per_step"][0] > 10
