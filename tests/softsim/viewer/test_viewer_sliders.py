"""The live-slider declaration (``VIEW = LiveScene(...)``) and the run loop that reads it between
steps; playback of a growing frame list."""
import threading

import numpy as np
import pytest

from softsim.viewer.live import FolderFollower, RunControl, ViewProgress
from softsim.viewer.playback import Player
from softsim.viewer.sliders import ActuatorSlider, LiveScene, SliderValues


class FakeCable:
    name = "cable"

    def __init__(self):
        self.calls = []

    def set_shortening(self, value):
        self.calls.append(value)


class FakeScene:
    def __init__(self):
        self.components = [FakeCable()]

    def key_of(self, c):
        return c.name


def test_a_slider_shows_millimetres_and_gives_back_clipped_si_values():
    s = ActuatorSlider("cable", "shortening", 0.0, 0.02)
    assert s.label == "cable shortening (mm)" and s.shown(0.02) == pytest.approx(20.0)
    assert s.si(5.0) == pytest.approx(0.005) and s.si(50.0) == 0.02 and s.start == 0.0
    p = ActuatorSlider("cavity", "pressure", 0.0, 30e3, initial=10e3)
    assert p.label == "cavity pressure (kPa)" and p.shown(p.start) == pytest.approx(10.0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(setting="speed", low=0, high=1), "unknown setting 'speed'"),
    (dict(setting="shortening", low=1, high=0), "low < high"),
    (dict(setting="shortening", low=0, high=np.inf), "finite"),
    (dict(setting="shortening", low=0, high=1, initial=2), "outside"),
])
def test_a_bad_slider_is_refused_with_its_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ActuatorSlider("cable", **kwargs)


def test_binding_names_the_missing_component_or_setting():
    scene = FakeScene()
    with pytest.raises(ValueError, match="no component 'cavity'.*cable"):
        ActuatorSlider("cavity", "pressure", 0, 1).bind(scene)
    with pytest.raises(ValueError, match="no setting 'tension'"):
        ActuatorSlider("cable", "tension", 0, 1).bind(scene)


def test_live_scene_checks_its_declaration():
    with pytest.raises(TypeError, match="build"):
        LiveScene(build=None)
    with pytest.raises(ValueError, match="same actuator setting"):
        LiveScene(build=FakeScene, sliders=[ActuatorSlider("cable", "shortening", 0, 1)] * 2)
    with pytest.raises(ValueError, match="dt"):
        LiveScene(build=FakeScene, dt=0.0)


def test_the_run_loop_applies_only_the_sliders_that_moved():
    scene = FakeScene()
    s = ActuatorSlider("cable", "shortening", 0.0, 0.02)
    values = SliderValues([s])
    assert values.apply_changed(scene) and scene.components[0].calls == [0.0]
    assert not values.apply_changed(scene)                  # nothing moved: nothing applied
    values.set(s, 12.0)                                     # the GUI shows mm
    assert values.apply_changed(scene) and scene.components[0].calls == [0.0, 0.012]


def test_the_player_steps_loops_and_follows_a_growing_run():
    frames, seen = [0, 1, 2], []
    player = Player(lambda: len(frames), seen.append, fps=50)
    player.step(1), player.step(1), player.step(1)
    assert seen == [1, 2, 0]                                # wraps round
    player.seek(99)
    assert player.index == 2
    player.play(), player.tick()
    assert player.index == 0
    player.pause(), player.tick()
    assert player.index == 0
    player.seek(2)
    frames.append(3)
    player.frame_added()
    assert player.index == 3                               # at the end: follows the new frame
    player.seek(0)
    frames.append(4)
    player.frame_added()
    assert player.index == 0                               # looking back: stays


def test_pause_holds_the_run_loop_until_resumed():
    control = RunControl()
    control.pause()
    done = threading.Event()
    worker = threading.Thread(target=lambda: (control.wait_while_paused(0.01), done.set()))
    worker.start()
    assert not done.wait(0.2)
    control.resume()
    assert done.wait(2.0)
    worker.join()


def test_the_progress_hook_calls_the_step_function_after_each_update(tmp_path):
    steps = []
    bar = ViewProgress(None, lambda: steps.append(1))(total=3, desc="x")
    bar.update(1), bar.set_postfix(a=1), bar.update(1), bar.close()
    assert steps == [1, 1]


def test_the_folder_follower_returns_each_new_frame_once(tmp_path):
    from _viewer_helpers import write_run_folder

    import os
    write_run_folder(tmp_path, frames=4, name="old")           # an earlier run's series
    os.utime(tmp_path / "old.pvd", (1e9, 1e9))
    follower = FolderFollower(tmp_path)
    assert follower.poll() == []
    write_run_folder(tmp_path, frames=2)
    assert [f.time for f in follower.poll()] == [0.0, 0.1]
    assert follower.poll() == []
    write_run_folder(tmp_path, frames=3)
    assert [f.time for f in follower.poll()] == [0.2]
