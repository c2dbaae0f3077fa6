"""Trajectory files: exact round trips and a clear DataError for every malformed file."""
import json

import numpy as np
import pytest

from learning.data import (CSV_HEADER, Trajectory, TrajectoryCSVWriter, format_csv_row,
                           read_trajectories, read_trajectory, write_trajectory)
from learning.errors import DataError


def random_trajectory(K=25, seed=0):
    rng = np.random.default_rng(seed)
    inputs = rng.uniform(0, 30, (K, 2))
    states = np.cumsum(rng.normal(0, 7.3, (K + 1, 3)), axis=0)
    states[:, 2] = (states[:, 2] + 180) % 360 - 180
    return Trajectory(inputs, states, {"source": "test", "seed": seed, "policy": "random"})


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_round_trip_is_bit_exact(tmp_path, suffix):
    traj = random_trajectory()
    traj.inputs[3, 0] = 0.1 + 0.2          # a float whose shortest repr has 17 digits
    traj.states[4, 1] = 1e-300
    path = write_trajectory(traj, tmp_path / f"t{suffix}")
    back = read_trajectory(path)
    assert np.array_equal(back.inputs, traj.inputs)
    assert np.array_equal(back.states, traj.states)
    assert back.metadata["seed"] == 0 and back.metadata["units"] == {"length": "mm", "angle": "deg"}


def test_csv_layout_header_sidecar_and_empty_final_inputs(tmp_path):
    traj = random_trajectory(K=3)
    path = write_trajectory(traj, tmp_path / "t.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == CSV_HEADER == "step,l1_mm,l2_mm,y1_mm,y2_mm,theta_deg"
    assert len(lines) == traj.n_steps + 2
    assert lines[-1].split(",")[:3] == ["3", "", ""]
    assert json.loads((tmp_path / "t.json").read_text())["policy"] == "random"
    assert not list(tmp_path.glob("*.tmp"))     # atomic writes leave no temporaries


def test_format_csv_row_and_incremental_writer_give_write_trajectory_bytes(tmp_path):
    traj = random_trajectory(K=6)
    whole = write_trajectory(traj, tmp_path / "whole.csv").read_bytes()
    with TrajectoryCSVWriter(tmp_path / "inc.csv", metadata=traj.metadata) as w:
        for k in range(4):
            w.append(k, *traj.inputs[k], *traj.states[k])
    with TrajectoryCSVWriter(tmp_path / "inc.csv") as w:      # resume: appends, no 2nd header
        for k in range(4, 6):
            w.append(k, *traj.inputs[k], *traj.states[k])
        w.finish(6, *traj.states[6])
    assert (tmp_path / "inc.csv").read_bytes() == whole
    rows = "".join(format_csv_row(k, *traj.inputs[k], *traj.states[k]) for k in range(6))
    assert whole.decode() == CSV_HEADER + "\n" + rows + format_csv_row(6, None, None, *traj.states[6])


def test_partial_file_of_an_interrupted_collector(tmp_path):
    traj = random_trajectory(K=5)
    text = CSV_HEADER + "\n" + "".join(format_csv_row(k, *traj.inputs[k], *traj.states[k])
                                       for k in range(4))
    path = tmp_path / "p.csv"
    path.write_text(text + "4,1.0,2")           # half-written line
    with pytest.raises(DataError, match="line 6: 3 fields"):
        read_trajectory(path)
    (tmp_path / "q.csv").write_text(text)
    with pytest.raises(DataError, match="line 5.*last row"):
        read_trajectory(tmp_path / "q.csv")
    part = read_trajectory(path, partial=True)
    assert part.n_steps == 3                     # the input of step 3 had no recorded outcome
    assert np.array_equal(part.states, traj.states[:4])
    assert np.array_equal(part.inputs, traj.inputs[:3])


def test_pairs_are_increments_with_wrapped_theta():
    states = np.array([[0, 0, 170.0], [1, 2, -175.0], [3, 2, 179.0]])
    traj = Trajectory(np.array([[1.0, 2.0], [3.0, 4.0]]), states)
    Z, dX = traj.pairs()
    assert np.allclose(Z, [[1, 2, 170], [3, 4, -175]])
    assert np.allclose(dX, [[1, 2, 15], [2, 0, -6]])


def test_read_trajectories_expands_directories_sorted(tmp_path):
    for name, seed in (("b.csv", 2), ("a.npz", 1), ("c.csv", 3)):
        write_trajectory(random_trajectory(seed=seed), tmp_path / name)
    (tmp_path / "notes.txt").write_text("ignored")
    trajs = read_trajectories([tmp_path])
    assert [t.metadata["seed"] for t in trajs] == [1, 2, 3]
    with pytest.raises(DataError):
        read_trajectories([tmp_path / "empty_dir_that_does_not_exist"])


GOOD = [CSV_HEADER, "0,1.0,2.0,0.0,0.0,0.0", "1,3.0,4.0,1.0,0.5,2.0", "2,,,2.0,1.0,4.0"]


def _variant(lines, i, new):
    out = list(lines)
    out[i] = new
    return out


MALFORMED = {
    "missing column": ([",".join(CSV_HEADER.split(",")[:-1])] + [",".join(r.split(",")[:-1]) for r in GOOD[1:]],
                       r"line 1.*missing column 'theta_deg'"),
    "wrong units": (_variant(GOOD, 0, CSV_HEADER.replace("y1_mm", "y1_m")), r"line 1.*wrong units"),
    "NaN": (_variant(GOOD, 2, "1,3.0,nan,1.0,0.5,2.0"), r"line 3.*'l2_mm'.*not finite"),
    "inf state": (_variant(GOOD, 2, "1,3.0,4.0,inf,0.5,2.0"), r"line 3.*'y1_mm'.*not finite"),
    "not a number": (_variant(GOOD, 1, "0,abc,2.0,0.0,0.0,0.0"), r"line 2.*not a number"),
    "non-monotone step": (_variant(GOOD, 2, "5,3.0,4.0,1.0,0.5,2.0"), r"line 3.*step 5 out of order"),
    "repeated step": (_variant(GOOD, 2, "0,3.0,4.0,1.0,0.5,2.0"), r"line 3.*step 0 out of order"),
    "empty input before the end": (_variant(GOOD, 2, "1,,,1.0,0.5,2.0"), r"line 3.*only the last row"),
    "one input empty": (_variant(GOOD, 2, "1,3.0,,1.0,0.5,2.0"), r"line 3.*only one of"),
    "final row with inputs": (_variant(GOOD, 3, "2,1.0,1.0,2.0,1.0,4.0"), r"line 4.*last row"),
    "wrong field count": (_variant(GOOD, 2, "1,3.0,4.0,1.0,0.5"), r"line 3.*5 fields"),
    "step not integer": (_variant(GOOD, 2, "1.5,3.0,4.0,1.0,0.5,2.0"), r"line 3.*not an integer"),
    "header only": ([CSV_HEADER], r"no data rows"),
    "empty file": ([], r"empty file"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_every_malformed_csv_raises_data_error_naming_file_and_line(tmp_path, case):
    lines, pattern = MALFORMED[case]
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + ("\n" if lines else ""))
    with pytest.raises(DataError, match=pattern) as info:
        read_trajectory(path)
    assert str(path) in str(info.value)


def test_good_reference_file_is_accepted(tmp_path):
    path = tmp_path / "good.csv"
    path.write_text("\n".join(GOOD) + "\n")
    traj = read_trajectory(path)
    assert traj.n_steps == 2 and traj.states[-1, 2] == 4.0


@pytest.mark.parametrize("sidecar, pattern", [
    ('{"units": {"length": "m", "angle": "deg"}}', "wrong units"),
    ('{"units": {"length": "mm", "angle": "rad"}}', "wrong units"),
    ("{not json", "unreadable metadata"),
    ("[1, 2]", "JSON object"),
])
def test_bad_sidecar_raises_data_error(tmp_path, sidecar, pattern):
    path = tmp_path / "t.csv"
    path.write_text("\n".join(GOOD) + "\n")
    (tmp_path / "t.json").write_text(sidecar)
    with pytest.raises(DataError, match=pattern) as info:
        read_trajectory(path)
    assert "t.json" in str(info.value)


def test_bad_npz_and_unknown_suffix_raise_data_error(tmp_path):
    np.savez(tmp_path / "x.npz", inputs=np.zeros((3, 2)), states=np.zeros((3, 3)))
    with pytest.raises(DataError, match=r"x\.npz.*one more state"):
        read_trajectory(tmp_path / "x.npz")
    np.savez(tmp_path / "y.npz", inputs=np.zeros((3, 2)))
    with pytest.raises(DataError, match=r"y\.npz.*missing"):
        read_trajectory(tmp_path / "y.npz")
    np.savez(tmp_path / "z.npz", inputs=np.array([[0.0, np.nan]]), states=np.zeros((2, 3)))
    with pytest.raises(DataError, match=r"z\.npz.*non-finite"):
        read_trajectory(tmp_path / "z.npz")
    (tmp_path / "t.txt").write_text("x")
    with pytest.raises(DataError, match="unknown trajectory format"):
        read_trajectory(tmp_path / "t.txt")
    with pytest.raises(DataError, match="no such"):
        read_trajectory(tmp_path / "missing.csv")


def test_trajectory_rejects_inconsistent_arrays():
    with pytest.raises(DataError, match="one more state"):
        Trajectory(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(DataError, match="shape"):
        Trajectory(np.zeros((3, 3)), np.zeros((4, 3)))
    with pytest.raises(DataError):
        format_csv_row(0, 1.0, float("nan"), 0, 0, 0)
