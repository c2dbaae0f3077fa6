"""Headless matplotlib pictures of softsim runs (SI units in, millimetres on the axes).

* :func:`render_surface` -- PNG of the deformed boundary surface coloured by displacement (or any
  per-vertex / per-face scalar, e.g. stress);
* :func:`render_scene` -- the body with everything its scene's components draw (obstacles, the
  floor, cables; :mod:`softsim.io.parts`), in 3-D;
* :func:`render_gait_animation` -- GIF or MP4 (ffmpeg bundled by imageio-ffmpeg) of a motion, 3-D or top view;
* :func:`plot_path` -- the robot's planar path with heading arrows;
* :func:`plot_states` -- time series of (y1, y2, theta) and the cable inputs per gait step.

Every figure is a :class:`matplotlib.figure.Figure` on its own Agg canvas: importing this package
or calling its functions never touches pyplot or changes the user's matplotlib backend.
"""
from .animation import render_gait_animation
from .path import plot_path, plot_states
from .scene_picture import render_scene
from .surface import render_surface

__all__ = ["render_surface", "render_scene", "render_gait_animation", "plot_path", "plot_states"]
