"""An interactive 3-D viewer in the browser (viser): replay a run folder, watch a scene live, or
show one inline in Jupyter. See ``docs/viewer.md``.

- :func:`open_run` -- the frames of a run folder / ``.pvd`` / trajectory CSV;
- :class:`Viewer` -- the server (time slider, play/pause/step, camera presets, colour fields);
- :func:`show` -- inline display in a notebook (``scene.show()`` calls it);
- :class:`ActuatorSlider` -- how a scene declares its actuators' sliders for ``softsim run --view``.

Importing this package does not import viser (the scenes import :class:`ActuatorSlider`).
"""
from .sliders import ActuatorSlider, LiveScene

__all__ = ["open_run", "Viewer", "LiveFrames", "show", "ActuatorSlider", "LiveScene", "frame_from_scene"]


def __getattr__(name):
    if name == "open_run":
        from .sources import open_run
        return open_run
    if name in ("Viewer", "LiveFrames"):
        from . import server
        return getattr(server, name)
    if name == "show":
        from .notebook import show
        return show
    if name == "frame_from_scene":
        from .scene_frame import frame_from_scene
        return frame_from_scene
    raise AttributeError(f"module 'softsim.viewer' has no attribute {name!r}")
