"""The PneuNet scene: six chambers inflated under pressure control bend the finger toward its
strain-limiting layer; per-chamber volume control then reports the pressures it takes."""

import numpy as np
import pytest

from _scene_loader import load



def test_pneunet_bends_toward_its_strain_limiting_layer_and_reports_pressures(tmp_path, capsys):
    scene = load("pneunet")
    scene.TARGET_TETS = 2000                                        # a coarser finger: the same behaviour, faster
    summary = scene.run(tmp_path, steps=2)
    table = np.loadtxt(tmp_path / "pneunet_tip.csv", delimiter=",", skiprows=1)
    n = scene.CHAMBERS
    assert table.shape == (4, 1 + 2 * n + 4)      # phase, pressures, volumes, tip, iterations; rest, 2 steps, volume control
    assert np.array_equal(table[:, 0], [0, 1, 1, 2])
    pressures, volumes, tip_z = table[:, 1:1 + n], table[:, 1 + n:1 + 2 * n], table[:, -2]
    assert np.allclose(pressures[1], 10.0) and np.allclose(pressures[2], 20.0)
    assert np.all(np.diff(volumes[:3], axis=0) > 0)                 # every chamber grows with pressure
    assert tip_z[2] < tip_z[1] < tip_z[0] - 0.5                    # the tip curls down, toward the layer
    held, released = pressures[3, :n // 2], pressures[3, n // 2:]
    assert np.all(np.abs(held - 20.0) < 1.0) and np.all(released < 15.0)   # the multipliers: the pressures
    assert np.allclose(volumes[3, :n // 2], volumes[2, :n // 2], rtol=1e-9)
    assert summary["tip_deflection_mm"] > 5.0
    for name in ("tip_trajectory.png", "pneunet.png", "pneunet.pvd"):
        assert (tmp_path / name).stat().st_size > 0
    from softsim.io import read_run_folder
    run = read_run_folder(tmp_path)
    assert run.kinds == {"pneunet": "static"} and run.times["pneunet"] == [0.0, 0.5, 1.0, 1.5]
    walls = run.series["pneunet"][2]["cavities"]                     # every chamber's wall, its pressure and volume
    assert walls.field_data["cavity_names"].tolist() == [f"chamber_{k}" for k in range(n)]
    assert np.allclose(walls.cell_data["pressure_Pa"][0], 20e3)
    assert np.allclose(walls.field_data["volume_m3"] * 1e9, volumes[2], rtol=1e-6)
    assert run.series["pneunet"][0]["body"].field_data["region_names"].tolist() == ["elastomer", "strain_limiting"]
    printed = capsys.readouterr().out
    assert "chamber_5   volume" in printed and "pressure kPa" in printed
