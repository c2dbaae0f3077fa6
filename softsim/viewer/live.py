"""``softsim run SCRIPT --view``: the viewer fed while a scene runs.

Two ways, picked by the script:

- a script that declares ``VIEW = LiveScene(...)`` (:mod:`.sliders`) runs the **live loop**
  (:func:`run_live_scene`): build the scene, then between steps read the actuator sliders, apply
  what changed, solve (static) or step (dynamic), draw; "pause" holds the loop;
- any other script runs its own ``run(out_dir, steps, progress)``; every progress update (the
  scripts call it once per step) draws the frames its ``.pvd`` series gained
  (:class:`FolderFollower`), and "pause" holds the script there (:class:`ViewProgress`).
"""
from __future__ import annotations

import threading
import time
from pathlib import Path

from .run_frames import PvdRun, series_in
from .sliders import SliderValues


class RunControl:
    """Pause/resume of a running scene, shared by the GUI (a button) and the run loop."""

    def __init__(self):
        self._running = threading.Event()
        self._running.set()

    @property
    def paused(self) -> bool:
        return not self._running.is_set()

    def pause(self):
        self._running.clear()

    def resume(self):
        self._running.set()

    def wait_while_paused(self, poll: float = 0.1):
        """Return once resumed (polls so that Ctrl-C reaches the main thread)."""
        while not self._running.wait(poll):
            pass


def add_run_controls(viewer, control: RunControl, sliders=(), values: SliderValues | None = None):
    """A "Simulation" folder in the viewer's GUI: pause/resume and one slider per actuator."""
    gui = viewer.controls
    with gui.add_folder("Simulation"):
        button = gui.add_button("pause simulation")
        status = gui.add_markdown("running")

        @button.on_click
        def _(_event):
            if control.paused:
                control.resume()
                button.label, status.content = "pause simulation", "running"
            else:
                control.pause()
                button.label, status.content = "resume simulation", "paused"

        for s in sliders:
            handle = gui.add_slider(s.label, min=s.shown(s.low), max=s.shown(s.high),
                                    step=(s.shown(s.high) - s.shown(s.low)) / s.steps, initial_value=s.shown(s.start))

            def on_update(_event, s=s, handle=handle):
                values.set(s, handle.value)

            handle.on_update(on_update)
    return button


class FolderFollower:
    """New frames of the longest ``.pvd`` series in ``out_dir`` since the last :meth:`poll` (of the
    series written since ``since``, a ``time.time()``: an earlier run's leftovers are not followed)."""

    def __init__(self, out_dir, since: float | None = None):
        self.out_dir = Path(out_dir)
        self.since = time.time() if since is None else since
        self.series = None
        self.seen = 0
        self.kind = None      # the series' kind once known ("dynamic", "static")

    def poll(self) -> list:
        if self.series is None:
            found = [p for p in series_in(self.out_dir, skip_unreadable=True) if p.stat().st_mtime >= self.since - 1.0]
            if not found:
                return []
            self.series = found[0]
        try:
            run = PvdRun(self.series)
        except Exception:   # an index being rewritten, or an empty one: try again at the next step
            return []
        self.kind = run.kind
        frames = [run.frame(k) for k in range(self.seen, len(run))]
        self.seen = len(run)
        return frames


class ViewProgress:
    """A progress factory (the scene-script protocol's ``progress``) whose bars, on every
    ``update``, call ``on_step()`` (draw the new frames, wait while paused) after ``inner``'s
    bar (tqdm, or nothing when ``inner`` is None)."""

    def __init__(self, inner, on_step):
        self.inner, self.on_step = inner, on_step

    def __call__(self, total=None, desc=None, **kwargs):
        return _Bar(self.inner(total=total, desc=desc, **kwargs) if self.inner else None, self.on_step)


class _Bar:
    def __init__(self, bar, on_step):
        self.bar, self.on_step = bar, on_step

    def update(self, k=1):
        if self.bar is not None:
            self.bar.update(k)
        self.on_step()

    def set_postfix(self, *args, **kwargs):
        if self.bar is not None:
            self.bar.set_postfix(*args, **kwargs)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run_script_viewed(module, out_dir, steps, progress, viewer, control: RunControl) -> dict:
    """Run a script's own ``run()`` with ``viewer`` fed from its output folder (see the module
    docstring); returns its summary."""
    follower = FolderFollower(out_dir)

    def on_step():
        for frame in follower.poll():
            viewer.add_frame(frame)
        if follower.kind is not None:
            viewer.source.kind = follower.kind
        control.wait_while_paused()

    summary = module.run(out_dir, steps=steps, progress=ViewProgress(progress, on_step))
    for frame in follower.poll():
        viewer.add_frame(frame)
    return summary


def run_live_scene(declaration, viewer, control: RunControl, steps=None, stop: threading.Event | None = None,
                   values: SliderValues | None = None) -> int:
    """The live loop of a ``LiveScene`` declaration (see the module docstring). Runs until
    ``stop`` is set (or ``steps`` steps when given); returns the steps taken."""
    from .scene_frame import frame_from_scene

    scene = declaration.build()
    values = values or SliderValues(declaration.sliders)
    for s in declaration.sliders:
        s.bind(scene)      # a bad declaration fails now, not at the first slider move
    integrator = None
    if declaration.dt is not None:
        from ..solver import ImplicitEuler
        integrator = ImplicitEuler(scene, declaration.dt, **declaration.integrator_options)
    values.apply_changed(scene)
    if integrator is None:
        scene.solve_static("live view: ")
    viewer.add_frame(frame_from_scene(scene, 0.0))
    stop = stop or threading.Event()
    taken = 0
    while not stop.is_set() and (steps is None or taken < steps):
        control.wait_while_paused()
        changed = values.apply_changed(scene)
        if integrator is not None:
            integrator.step()
            t = integrator.time
        elif changed:
            scene.solve_static("live view: ")
            t = float(taken + 1)
        else:
            time.sleep(0.05)
            continue
        taken += 1
        viewer.add_frame(frame_from_scene(scene, t))
    return taken
