"""``softsim calibrate``: synthesize a bench log, fit it, print the table and write the JSON;
bad input is one clear error line and exit code 2."""
import json

import pytest

from softsim.cli import main


def test_synthesize_then_fit_the_finger(tmp_path, capsys):
    data, out = tmp_path / "finger.csv", tmp_path / "fit.json"
    assert main(["calibrate", "finger", "--synthesize", str(data), "--noise-mm", "0.1", "--seed", "2"]) == 0
    assert "6 actuations x 6 markers" in capsys.readouterr().out
    markers = tmp_path / "finger_markers.csv"
    assert markers.read_text().startswith("marker,x_mm,y_mm,z_mm\n")
    assert main(["calibrate", "finger", str(data), "--markers", str(markers), "--fit", "finger.E",
                 "--initial", "finger.E=450e3",
                 "--truth", "finger.E=600e3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "finger.E" in printed and "95% interval" in printed and "residuals: rms" in printed
    report = json.loads(out.read_text())
    row = report["parameters"][0]
    assert row["name"] == "finger.E" and row["initial"] == 450e3
    assert abs(row["value"] / 600e3 - 1) < 0.01 and row["interval95"][0] < 600e3 < row["interval95"][1]
    assert report["converged"] and report["identifiable"]
    assert set(report["residuals_mm"]["per_marker_rms"]) == set(report["markers"])


@pytest.mark.parametrize("argv, message", [
    (["calibrate", "finger"], "give a measurement CSV"),
    (["calibrate", "robot_x", "--synthesize", "x.csv"], "unknown setup 'robot_x'"),
    (["calibrate", "finger", "--synthesize", "x.csv", "--fit", "tip.E"], "unknown parameter 'tip.E'"),
    (["calibrate", "finger", "--synthesize", "x.csv", "--truth", "finger.E=-3"], "must be > 0"),
    (["calibrate", "finger", "--synthesize", "x.csv", "--initial", "grid.E=1"], "not among the fitted"),
])
def test_bad_arguments_are_one_error_line(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_malformed_csv_names_the_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("cable.tension_N,marker,x_mm,y_mm,z_mm\n0.2,m1,1,2,3\n0.3,m1,1,oops,3\n")
    assert main(["calibrate", "finger", str(bad)]) == 2
    assert "line 3, column 'y_mm': 'oops' is not a number" in capsys.readouterr().err


def test_an_actuation_the_actuator_cannot_take_is_named(tmp_path, capsys):
    bad = tmp_path / "pressure.csv"
    bad.write_text("cable.pressure_Pa,marker,x_mm,y_mm,z_mm\n100,m1,1,2,3\n")
    assert main(["calibrate", "finger", str(bad)]) == 2
    assert "line 1, column 'cable.pressure_Pa': actuator 'cable' (Cable) has no pressure control" in capsys.readouterr().err
