"""The calibration CSV (softsim.calibration.measurements): round trip, and every malformed file
refused with a message naming its line and column."""
import numpy as np
import pytest

from softsim.calibration.measurements import (MeasurementFileError, Measurements, read_marker_file,
                                              read_measurements)
from softsim.units import MM

GOOD = """# a bench log
left.tension_N,right.shortening_mm,marker,x_mm,y_mm,z_mm
1.0,0.0,a,1.0,2.0,3.0
1.0,0.0,b,4.0,5.0,6.0
2.0,5.0,a,1.5,2.5,3.5
"""


def write(tmp_path, text, name="m.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_reads_actuations_markers_and_positions_in_si(tmp_path):
    m = read_measurements(write(tmp_path, GOOD))
    assert m.actuation_columns == ["left.tension_N", "right.shortening_mm"]
    assert m.actuations.tolist() == [[1.0, 0.0], [2.0, 5.0]]
    assert m.markers == ["a", "b"]
    assert np.allclose(m.positions[0, 1], np.array([4.0, 5.0, 6.0]) * MM)
    assert m.observed.tolist() == [[True, True], [True, False]]      # b not seen in the second actuation
    assert m.n_points == 3
    assert m.actuation_settings(1) == [("left", "set_tension", 2.0), ("right", "set_shortening", 5.0 * MM)]


def test_write_then_read_is_the_same(tmp_path):
    m = read_measurements(write(tmp_path, GOOD))
    m.write(tmp_path / "again.csv")
    back = read_measurements(tmp_path / "again.csv")
    assert back.actuation_columns == m.actuation_columns and back.markers == m.markers
    assert np.array_equal(back.actuations, m.actuations)
    assert np.allclose(back.positions, m.positions, equal_nan=True, atol=1e-9)


@pytest.mark.parametrize("text, message", [
    ("", "no header"),
    ("left.tension_N,marker,x_mm,y_mm\n", "lacks the column"),
    ("marker,x_mm,y_mm,z_mm\na,1,2,3\n", "no actuation column"),
    ("left.force_kg,marker,x_mm,y_mm,z_mm\n1,a,1,2,3\n", "line 1, column 'left.force_kg'"),
    ("left.tension_N,marker,x_mm,y_mm,z_mm\n1,a,1,2\n", "line 2: 4 fields"),
    ("left.tension_N,marker,x_mm,y_mm,z_mm\n1,a,1,two,3\n", "line 2, column 'y_mm': 'two' is not a number"),
    ("left.tension_N,marker,x_mm,y_mm,z_mm\nnan,a,1,2,3\n", "line 2, column 'left.tension_N'"),
    ("left.tension_N,marker,x_mm,y_mm,z_mm\n1,a,1,2,3\n1,a,1,2,3\n", "line 3: marker 'a' measured twice"),
    ("left.tension_N,marker,x_mm,y_mm,z_mm\n1,,1,2,3\n", "line 2, column 'marker': empty"),
    ("left.tension_N,marker,x_mm,y_mm,z_mm\n", "no measurement rows"),
    ("left.tension_N,marker,x_mm,x_mm,y_mm,z_mm\n", "duplicate column"),
])
def test_malformed_files_are_refused_naming_line_and_column(tmp_path, text, message):
    with pytest.raises(MeasurementFileError, match=message.replace("(", r"\(")):
        read_measurements(write(tmp_path, text))


def test_unknown_markers_and_actuators_are_named(tmp_path):
    path = write(tmp_path, GOOD)
    with pytest.raises(MeasurementFileError, match=r"line 4, column 'marker': unknown marker 'b'"):
        read_measurements(path, known_markers=["a"])
    with pytest.raises(MeasurementFileError, match=r"column 'right.shortening_mm': unknown actuator 'right'"):
        read_measurements(path, known_actuators={"left": None})


def test_missing_file_is_named(tmp_path):
    with pytest.raises(MeasurementFileError, match="not found"):
        read_measurements(tmp_path / "nope.csv")


def test_marker_file(tmp_path):
    markers = read_marker_file(write(tmp_path, "marker,x_mm,y_mm,z_mm\nm1,1,2,3\nm2,0,0,-1\n"))
    assert list(markers) == ["m1", "m2"] and np.allclose(markers["m2"], [0, 0, -1e-3])
    with pytest.raises(MeasurementFileError, match="line 3: marker 'm1' given twice"):
        read_marker_file(write(tmp_path, "marker,x_mm,y_mm,z_mm\nm1,1,2,3\nm1,0,0,-1\n", "dup.csv"))
    with pytest.raises(MeasurementFileError, match="line 1: the header must be"):
        read_marker_file(write(tmp_path, "id,x,y,z\n", "bad.csv"))


def test_measurements_object_is_a_plain_record():
    m = Measurements(["c.tension_N"], np.array([[1.0]]), ["m1"], np.full((1, 1, 3), np.nan))
    assert m.n_points == 0
