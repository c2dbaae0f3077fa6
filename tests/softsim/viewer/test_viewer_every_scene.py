"""Every shipped scene, run in its fast mode, is viewable: ``softsim run --view``'s follower draws
its frames while it runs, and ``softsim view`` of its run folder serves the page and draws the
parts the scene has (its floor, obstacles, cables, cavity walls; every body of a multibody run).
An experiment's run folder (the fake robot's trajectory) replays on its floor with its path.
Served in-process on a free port, fetched over HTTP, no browser."""
import threading
import time
import urllib.request
from pathlib import Path

import pytest

from softsim.commands.run import load_scene_script
from softsim.viewer import LiveFrames, Viewer, open_run
from softsim.viewer.live import RunControl, run_live_scene, run_script_viewed
from softsim.viewer.sliders import LiveScene, SliderValues

REPO = Path(__file__).resolve().parents[3]

#: scene -> (--steps, the parts its frames draw besides /body/body; the bodies of a multibody run)
SCENES = {
    "cantilever": (2, set()),
    "cube_drop": (10, {"/floor"}),
    "finger": (2, {"/cables"}),
    "finger_obstacle": (2, {"/cables", "/obstacles"}),
    "multi_cavity": (2, {"/cables", "/cavities"}),
    "pneunet": (2, {"/cavities"}),
    "finger_inverse": (1, {"/cables"}),
    "multi_cavity_inverse": (1, {"/cables", "/cavities"}),
    "inchworm_walk": (1, {"/cables"}),
    "inchworm_floor": (1, {"/cables", "/floor"}),
    "inchworm_floor_picture": (None, {"/cables", "/floor"}),
    "pneunet_inverse": (1, {"/cavities"}),
    "trunk_inverse": (1, {"/cables"}),
    "gripper": (2, {"/body/finger-1", "/body/finger-2", "/body/finger-3", "/body/object"}),
}
#: The scenes run by default (a few seconds each); the others are marked slow.
FAST = {"cantilever", "cube_drop", "finger", "finger_obstacle", "multi_cavity", "pneunet", "finger_inverse"}


def serve(source):
    """A viewer of ``source`` on a free port, its page fetched; returns (viewer, page bytes)."""
    viewer = Viewer(source, port=0)
    with urllib.request.urlopen(viewer.url, timeout=30) as response:
        assert response.status == 200
        page = response.read()
    assert b"<html" in page.lower() or b"<!doctype html" in page.lower()
    return viewer, page


def drawn_at_last_frame(viewer):
    viewer.show_frame(len(viewer.source) - 1)
    viewer._draw(len(viewer.source) - 1)
    return set(viewer.drawer._drawn)


def contact_pressure_at_last_frame(viewer):
    from softsim.viewer.colors import field_values

    values, _ = field_values(viewer.source.frame(len(viewer.source) - 1).bodies["body"], "contact pressure")
    return 0.0 if values is None else float(values.max())


@pytest.mark.parametrize("name", [pytest.param(n, marks=() if n in FAST else pytest.mark.slow) for n in SCENES])
def test_the_scene_is_viewed_live_and_replayed_with_its_parts(name, tmp_path):
    steps, parts = SCENES[name]
    module = load_scene_script(REPO / "scenes" / f"{name}.py")
    live = Viewer(LiveFrames(name), port=0)
    try:
        summary = run_script_viewed(module, tmp_path, steps, None, live, RunControl())
        assert isinstance(summary, dict) and len(live.source) >= 1
        live_parts = drawn_at_last_frame(live)
        live_pressure = contact_pressure_at_last_frame(live) if name == "finger_obstacle" else None
    finally:
        live.stop()
    bodies = {p for p in parts if p.startswith("/body/")}
    # the live view follows one series; the replay draws the run's bodies together
    assert (parts - bodies) <= live_parts and any(p.startswith("/body/") for p in live_parts)

    viewer, _ = serve(open_run(tmp_path))
    try:
        drawn = drawn_at_last_frame(viewer)
        if name == "finger_obstacle":   # the finger presses on the block: its contact pressure is coloured
            assert contact_pressure_at_last_frame(viewer) > 0 and live_pressure > 0
    finally:
        viewer.stop()
    assert parts | ({"/body/body"} if not bodies else bodies) <= drawn, drawn


@pytest.mark.parametrize("name", ["finger", "finger_obstacle", "multi_cavity", "pneunet"])
def test_a_declared_live_scene_draws_its_parts_at_each_step(name):
    """A static scene solves again when a slider moves (moved here once the first frame is drawn),
    a dynamic one steps; either way the next frame has every part."""
    module = load_scene_script(REPO / "scenes" / f"{name}.py")
    assert isinstance(module.VIEW, LiveScene)
    viewer = Viewer(LiveFrames(name), port=0)
    values = SliderValues(module.VIEW.sliders)
    first = module.VIEW.sliders[0]
    stop = threading.Event()

    def move_the_first_slider():
        deadline = time.time() + 300
        while not len(viewer.source) and time.time() < deadline:
            time.sleep(0.05)
        values.set(first, first.shown((first.low + first.high) / 2))
        if not stop.wait(300):
            stop.set()    # a live loop that never steps ends the test (it then fails on `taken`)

    mover = threading.Thread(target=move_the_first_slider, daemon=True)
    mover.start()
    try:
        taken = run_live_scene(module.VIEW, viewer, RunControl(), steps=1, stop=stop, values=values)
        stop.set()
        assert taken == 1 and len(viewer.source) == 2
        drawn = drawn_at_last_frame(viewer)
        if name == "finger_obstacle":   # the live frame carries the contact's pressure, as a run folder does
            assert contact_pressure_at_last_frame(viewer) > 0
    finally:
        viewer.stop()
    assert {"/body/body"} | (SCENES[name][1] - {"/floor"}) <= drawn


def test_an_experiment_run_folder_replays_the_robot_on_its_floor(tmp_path):
    from softsim.cli import main

    out = tmp_path / "experiment"
    assert main(["collect", "--policy", "random", "--steps", "4", "--out", str(out), "--robot", "fake",
                 "--workers", "1", "--no-progress", "--yes"]) == 0
    source = open_run(out)
    assert source.kind == "trajectory" and len(source) == 5
    viewer, _ = serve(source)
    try:
        drawn = drawn_at_last_frame(viewer)
    finally:
        viewer.stop()
    assert {"/body/body", "/floor", "/path"} <= drawn
