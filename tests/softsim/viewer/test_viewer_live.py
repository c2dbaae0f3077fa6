"""The viewer fed live: a scene's frame (body, cable, floor) and the live loop of a LiveScene, whose
slider moves change the solved shape; the frames reach a running Viewer."""
import threading
import time

import numpy as np
import pytest

from softsim.viewer.live import RunControl, run_live_scene
from softsim.viewer.sliders import ActuatorSlider, LiveScene, SliderValues

LENGTH = 0.06   # m


def small_scene():
    """A clamped 60 mm silicone bar with a cable along its top, on a floor plane below it."""
    import softsim
    from softsim import FixedBox, Material, Scene, SoftBody, box_mesh
    from softsim.actuators import Cable
    from softsim.contact import Contact, Plane

    softsim.init()
    mesh = box_mesh(hi=(LENGTH, 0.01, 0.01), divisions=(6, 1, 1))
    scene = Scene(SoftBody(mesh, Material(1e5, 0.45, 1000.0)))
    scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, 0.011, 0.011), name="clamp"))
    scene.add(Cable(np.array([[LENGTH - 1e-3, 0.005, 0.009], [1e-3, 0.005, 0.009]]), name="cable"))
    scene.add(Contact([Plane(point=(0, 0, -0.05), name="floor")]))
    return scene


def test_a_scene_frame_has_the_body_the_cable_and_a_floor_square():
    from softsim.viewer import frame_from_scene

    scene = small_scene()
    frame = frame_from_scene(scene, 0.0)
    body = frame.bodies["body"]
    np.testing.assert_allclose(body.rest, scene.body.rest_positions)
    assert set(body.cell_fields) == {"region", "von_mises_Pa"}
    assert frame.cables.names == ["cable"] and frame.cables.ends.shape == (1, 2, 3)   # two points: one segment
    np.testing.assert_allclose(frame.floor.vertices[:, 2], -0.05)
    assert frame.obstacles is None and frame.cavities is None


def test_the_live_loop_solves_again_when_a_slider_moves_and_feeds_the_viewer():
    from softsim.viewer import LiveFrames, Viewer

    slider = ActuatorSlider("cable", "shortening", 0.0, 0.004)
    declaration = LiveScene(build=small_scene, sliders=[slider])
    values = SliderValues([slider])
    viewer = Viewer(LiveFrames(), port=0)
    try:
        def move_slider():
            while len(viewer.source) < 1:
                time.sleep(0.05)
            values.set(slider, 3.0)                      # the GUI's mm: 3 mm
        mover = threading.Thread(target=move_slider)
        mover.start()
        taken = run_live_scene(declaration, viewer, RunControl(), steps=1, values=values)
        mover.join()
        assert taken == 1 and len(viewer.source) == 2
        first, pulled = viewer.source.frame(0), viewer.source.frame(1)
        assert first.cables.values[0] == pytest.approx(0.0, abs=1e-9)
        assert pulled.cables.values[0] > 0.0                           # the cable pulls now
        top_tip = np.argmax(first.bodies["body"].rest[:, 0] + first.bodies["body"].rest[:, 2])
        assert pulled.bodies["body"].displacement[top_tip, 0] < -1e-4  # and the tip moved back
        assert viewer.player.index == 1                                # the view followed
    finally:
        viewer.stop()
