"""The combined-actuation scene: two chambers controlled independently and a cable, under
force/pressure and displacement/volume control (the same state, the multipliers give back the
pressures and the tension), then implicit dynamics."""

import numpy as np
import pytest

from _scene_loader import load



def test_two_chambers_and_a_cable_in_static_and_dynamic_solves(tmp_path):
    scene = load("multi_cavity")
    scene.TARGET_TETS = 1500                                        # a coarser beam: the same behaviour, faster
    summary = scene.run(tmp_path, steps=4)
    table = np.loadtxt(tmp_path / "multi_cavity.csv", delimiter=",", skiprows=1)
    assert table.shape == (1 + 3 + 1 + 4, 11)
    assert np.array_equal(table[:, 0], [0, 1, 1, 1, 2, 3, 3, 3, 3])
    rest, left, both, pulled, held = table[:5]
    assert left[8] < rest[8] - 1.0                      # the left chamber alone bends the beam to the right
    assert abs(both[8] - rest[8]) < 0.2                 # both: straight again
    assert pulled[9] > both[9] + 2.0                    # the cable on top bends it up
    assert held[1:3] == pytest.approx([scene.PRESSURE / 1e3] * 2, rel=1e-6)     # multipliers: the pressures
    assert held[5] == pytest.approx(scene.TENSION, rel=1e-6)                    # and the tension
    assert summary["volume_vs_pressure_state_mm"] < 1e-6
    dynamic = table[5:]
    assert np.allclose(dynamic[:, 10], scene.DT * np.arange(1, 5))
    assert np.allclose(dynamic[:, 4], held[4], rtol=1e-8)                       # right chamber's volume held
    assert dynamic[-1, 1] == 0.0 and np.all(np.abs(np.diff(dynamic[:, 9])) > 0)   # vented, moving
    assert (tmp_path / "tip.png").stat().st_size > 0 and (tmp_path / "multi_cavity.png").stat().st_size > 0
    from softsim.io import read_run_folder
    run = read_run_folder(tmp_path)
    assert run.kinds == {"multi_cavity": "static", "multi_cavity_dynamic": "dynamic"}
    assert run.times["multi_cavity"] == [0.0, 0.25, 0.5, 0.75, 1.0] and run.times["multi_cavity_dynamic"] == [0.0, 0.02]
    pulled_frame = run.series["multi_cavity"][3]
    assert set(pulled_frame) == {"body", "cables", "cavities"}
    assert pulled_frame["cables"].cell_data["tension_N"][0] == pytest.approx(scene.TENSION)
    assert pulled_frame["cavities"].field_data["cavity_names"].tolist() == ["left", "right"]
    assert pulled_frame["cavities"].field_data["volume_m3"] * 1e9 == pytest.approx(pulled[3:5], rel=1e-5)
