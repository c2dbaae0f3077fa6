"""The inverse-actuation scenes run as a user runs them: reachable targets are met on the FEM
model to 0.1 mm, an unreachable one ends with an actuator at its bound, and the tables are written."""
import numpy as np
import pytest

from _scene_loader import load


def _table(path):
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_finger_inverse_tracks_its_targets_and_stops_at_the_tension_bound(tmp_path):
    module = load("finger_inverse")
    summary = module.run(tmp_path, steps=2)
    table = _table(tmp_path / "finger_inverse.csv")
    assert table.shape[0] == 3                      # two reachable targets and one beyond reach
    assert np.all(table[:-1, 4] <= 0.1), table[:, 4]
    assert np.all(table[:-1, 8] == 1)               # reached
    assert table[-1, 4] > 0.1 and table[-1, 5] == pytest.approx(module.MAX_TENSION)
    assert summary["max_error_reachable_mm"] <= 0.1 and (tmp_path / "finger_inverse.pvd").is_file()


def test_multi_cavity_inverse_finds_the_pressures_that_made_its_targets(tmp_path):
    module = load("multi_cavity_inverse")
    summary = module.run(tmp_path, steps=2)
    table = _table(tmp_path / "multi_cavity_inverse.csv")
    assert table.shape[0] == 3
    assert np.all(table[:-1, 4] <= 0.1), table[:, 4]
    # the actuation found is the one that made the target (3 actuators, a 3-D goal: unique here)
    assert np.allclose(table[:-1, 5:7], table[:-1, 8:10], atol=100.0)        # Pa
    assert np.allclose(table[:-1, 7], table[:-1, 10], atol=0.02)             # N
    assert table[-1, 4] > 0.1 and table[-1, 5] == pytest.approx(module.PRESSURE_RANGE[1])
    assert summary["error_unreachable_mm"] > 0.1


@pytest.mark.slow
def test_trunk_inverse_follows_its_circle(tmp_path):
    module = load("trunk_inverse")
    summary = module.run(tmp_path, steps=2)
    table = _table(tmp_path / "trunk_inverse.csv")
    assert table.shape[0] == 2 and np.all(table[:, 4] <= 0.1), table[:, 4]
    tensions = table[:, 5:13]
    assert np.all(tensions >= 0) and np.all(tensions <= module.MAX_TENSION + 1e-12)
    assert summary["max_error_mm"] <= 0.1


@pytest.mark.slow
def test_pneunet_inverse_reaches_its_targets_with_six_pressures(tmp_path):
    module = load("pneunet_inverse")
    summary = module.run(tmp_path, steps=2)
    table = _table(tmp_path / "pneunet_inverse.csv")
    assert table.shape[0] == 3 and np.all(table[:-1, 4] <= 0.1), table[:, 4]
    pressures = table[:, 5:11]
    assert np.all(pressures >= 0) and np.all(pressures <= module.MAX_PRESSURE + 1e-9)
    assert np.allclose(pressures[-1], module.MAX_PRESSURE)          # beyond reach: every chamber at its bound
    assert summary["error_unreachable_mm"] > 0.1
