"""write_csv_table: a scene's CSV with integer columns as integers (issue 30: Newton iteration
counts read ``9.000000000000000000e+00``), the floats exactly as np.savetxt writes them."""
import numpy as np
import pytest

from softsim.io import write_csv_table


def test_iterations_are_written_as_integers_and_floats_round_trip(tmp_path):
    rows = [(0.1, 1.0 / 3.0, 9), (2.5, -1e-9, 12)]
    path = write_csv_table(tmp_path / "t.csv", rows, "shortening_mm,tension_N,newton_iterations")
    lines = path.read_text().splitlines()
    assert lines[0] == "shortening_mm,tension_N,newton_iterations"
    assert [line.split(",")[-1] for line in lines[1:]] == ["9", "12"]
    assert lines[1].split(",")[1] == f"{1.0 / 3.0:.18e}"
    assert np.array_equal(np.loadtxt(path, delimiter=",", skiprows=1), np.array(rows, dtype=float))


def test_other_integer_columns_can_be_named_and_bad_tables_are_refused(tmp_path):
    path = write_csv_table(tmp_path / "t.csv", [(1, 0.5)], "phase,time_s", integer_columns=("phase",))
    assert path.read_text().splitlines()[1] == f"1,{0.5:.18e}"
    with pytest.raises(ValueError, match="names 2 columns, the rows have 3"):
        write_csv_table(tmp_path / "u.csv", [(1, 2, 3)], "a,b")
    with pytest.raises(ValueError, match="column newton_iterations must hold integers"):
        write_csv_table(tmp_path / "u.csv", [(1.0, 2.5)], "a,newton_iterations")
