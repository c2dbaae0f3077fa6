"""Reading run folders: the contract layout (rest points + displacement_m, every part) and the
earlier one (deformed points, the body only) give the same deformed body; trajectories place the
robot's rest mesh rigidly along the recorded path."""
import numpy as np
import pytest

from _viewer_helpers import bar_mesh, bend, write_run_folder
from softsim.errors import ConfigError
from softsim.viewer import open_run
from softsim.io.run_folder import read_index
from softsim.viewer.trajectory import TrajectoryRun, read_states


def test_both_layouts_give_the_same_rest_and_deformed_positions(tmp_path):
    contract = open_run(write_run_folder(tmp_path / "new", frames=3))
    legacy = open_run(write_run_folder(tmp_path / "old", frames=3, layout="legacy"))
    rest = bar_mesh().vertices
    for k in range(3):
        a, b = contract.frame(k).bodies["body"], legacy.frame(k).bodies["body"]
        np.testing.assert_allclose(a.rest, rest, atol=1e-12)
        np.testing.assert_allclose(b.rest, rest, atol=1e-12)
        np.testing.assert_allclose(a.positions, rest + bend(rest, k, 3), atol=1e-12)
        np.testing.assert_allclose(b.positions, a.positions, atol=1e-12)


def test_the_contract_parts_and_times_are_read(run_folder):
    run = open_run(run_folder)
    assert run.times == [0.0, 0.1, 0.2] and run.kind == "dynamic" and run.name == "bar"
    frame = run.frame(2)
    assert set(frame.bodies) == {"body"}
    assert frame.cables is not None and len(frame.cables.ends) > 0
    assert frame.cables.values == pytest.approx(np.full(len(frame.cables.ends), 1.0))
    assert frame.floor is not None and len(frame.floor.faces) == 2
    assert "von_mises_Pa" in frame.bodies["body"].cell_fields
    assert frame.bodies["body"].region_names == {0: "root", 1: "tip"} and frame.cables.names == ["tendon"]


def test_an_index_that_does_not_say_its_kind_reads_as_unknown(tmp_path):
    legacy = open_run(write_run_folder(tmp_path / "old", frames=2, layout="legacy"))
    assert legacy.kind is None and legacy.times == [0.0, 0.1]


def test_a_bad_index_is_a_clear_error(tmp_path):
    (tmp_path / "bad.pvd").write_text("<notes/>")
    with pytest.raises(ConfigError, match="bad.pvd.*not a readable .pvd series"):
        open_run(tmp_path)


def test_pvd_parts_are_grouped_by_time_and_named(run_folder):
    index = read_index(run_folder / "bar.pvd")
    assert index.times == [0.0, 0.1, 0.2] and index.kind == "dynamic" and index.declared
    assert [set(files) for files in index.files] == [{"body", "cables", "floor"}] * 3


def test_a_missing_frame_or_folder_is_a_clear_error(run_folder, tmp_path):
    (run_folder / "bar_000001.vtu").unlink()
    run = open_run(run_folder)
    with pytest.raises(ConfigError, match="missing.*bar_000001.vtu"):
        run.frame(1)
    with pytest.raises(ConfigError, match="no such run folder"):
        open_run(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="no .pvd series and no trajectory"):
        open_run(tmp_path / "empty")
    with pytest.raises(ConfigError, match="no series 'walk'.*bar"):
        open_run(run_folder, series="walk")


def write_trajectory(path, states_mm_deg):
    lines = ["step,l1_mm,l2_mm,y1_mm,y2_mm,theta_deg"]
    for k, (y1, y2, th) in enumerate(states_mm_deg):
        last = k == len(states_mm_deg) - 1
        lines.append(f"{k},{'' if last else 1.0},{'' if last else 2.0},{y1!r},{y2!r},{th!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_trajectory_places_the_rest_mesh_rigidly_at_each_pose(tmp_path):
    csv = write_trajectory(tmp_path / "exp" / "walk_000.csv", [(0.0, 0.0, 0.0), (10.0, 0.0, 0.0), (10.0, 5.0, 90.0)])
    np.testing.assert_allclose(read_states(csv)[2], [0.010, 0.005, np.pi / 2])
    run = open_run(tmp_path / "exp")
    assert isinstance(run, TrajectoryRun) and len(run) == 3
    f0, f2 = run.frame(0).bodies["body"], run.frame(2).bodies["body"]
    extent = f0.rest.max(axis=0) - f0.rest.min(axis=0)
    assert extent[0] == pytest.approx(0.120, rel=0.05)                 # the shipped inchworm, in metres
    assert "front" in f0.region_names.values()
    x0, x2 = f0.positions, f2.positions
    # rigid: every distance kept; centred where the state says, turned by theta
    i, j = 0, len(x0) - 1
    assert np.linalg.norm(x2[i] - x2[j]) == pytest.approx(np.linalg.norm(x0[i] - x0[j]))
    np.testing.assert_allclose(x2.mean(axis=0)[:2], [0.010, 0.005], atol=1e-12)
    d0, d2 = x0[j] - x0[i], x2[j] - x2[i]
    np.testing.assert_allclose(d2[:2], [-d0[1], d0[0]], atol=1e-12)     # a quarter turn about z
    assert run.frame(2).path.shape == (3, 3) and run.frame(2).floor is not None


def test_a_trajectory_with_a_missing_state_is_refused(tmp_path):
    csv = tmp_path / "bad.csv"
    csv.write_text("step,l1_mm,l2_mm,y1_mm,y2_mm,theta_deg\n0,1,2,0,0,0\n1,,,nan,0,0\n")
    with pytest.raises(ConfigError, match="line 3"):
        read_states(csv)


def test_an_unnamed_part_is_recognised_by_its_cells(run_folder):
    pvd = run_folder / "bar.pvd"
    pvd.write_text(pvd.read_text().replace(' name="cables"', "").replace(' name="floor"', ""))
    frame = open_run(run_folder).frame(1)
    assert set(frame.bodies) == {"body"} and frame.cables is not None and frame.obstacles is not None


def test_polylines_become_segments_carrying_their_cables_value():
    from softsim.viewer.frames import Polylines

    cables = Polylines.from_lines([np.zeros((3, 3)) + [[0, 0, 0], [1, 0, 0], [2, 0, 0]], np.ones((2, 3))],
                                  [5.0, 7.0], ["a", "b"])
    assert cables.ends.shape == (3, 2, 3) and cables.values.tolist() == [5.0, 5.0, 7.0]
    np.testing.assert_allclose(cables.ends[1], [[1, 0, 0], [2, 0, 0]])


def test_series_of_one_run_s_bodies_are_drawn_together_but_alternatives_are_not(tmp_path):
    from softsim.viewer.run_frames import SeriesGroup

    write_run_folder(tmp_path / "grip", name="finger-1")
    write_run_folder(tmp_path / "grip", name="finger-2", offset=(0.0, 0.05, 0.0))
    run = open_run(tmp_path / "grip")
    assert isinstance(run, SeriesGroup) and run.times == [0.0, 0.1, 0.2]
    frame = run.frame(2)
    assert set(frame.bodies) == {"finger-1", "finger-2"} and frame.cables is not None
    np.testing.assert_allclose(frame.bodies["finger-2"].rest - frame.bodies["finger-1"].rest, 0.0 * frame.bodies["finger-1"].rest + [0, 0.05, 0])
    assert open_run(tmp_path / "grip", series="finger-2").name == "finger-2"
    # the same body under another condition (same rest positions), or other times: shown alone
    write_run_folder(tmp_path / "pull", name="pull_a")
    write_run_folder(tmp_path / "pull", name="pull_b")
    write_run_folder(tmp_path / "pull", name="pull_c", frames=2, offset=(0.0, 0.05, 0.0))
    assert open_run(tmp_path / "pull").name == "pull_a"
