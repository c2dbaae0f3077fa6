"""The scenes that declare live sliders (``VIEW = LiveScene(...)`` for ``softsim run --view``)
declare them well: a build function, sliders over a sensible SI range for real settings. (Binding
them to the built scene is checked by the viewer's live-loop test, on a small scene.)"""
from pathlib import Path

import pytest

from softsim.commands.run import load_scene_script
from softsim.viewer.sliders import LiveScene

SCENES = Path(__file__).resolve().parents[2] / "scenes"
DECLARED = {"finger": {("cable", "shortening")}, "finger_obstacle": {("cable", "shortening")},
            "pneunet": {(f"chamber_{k}", "pressure") for k in range(6)},
            "multi_cavity": {("left", "pressure"), ("right", "pressure"), ("cable", "tension")}}


@pytest.mark.parametrize("name", sorted(DECLARED))
def test_the_scene_declares_its_actuator_sliders(name):
    module = load_scene_script(SCENES / f"{name}.py")
    view = module.VIEW
    assert isinstance(view, LiveScene) and callable(view.build)
    assert {(s.actuator, s.setting) for s in view.sliders} == DECLARED[name]
    for s in view.sliders:
        assert s.low == 0.0 and s.high > 0.0
    assert (view.dt is None) == (name != "multi_cavity")
