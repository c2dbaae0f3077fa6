"""The viewer: a viser server that draws frames of a run and its controls (see ``docs/viewer.md``).

    viewer = Viewer(open_run("out/finger"), port=8080)   # a finished run
    print(viewer.url); viewer.wait()                     # until Ctrl-C

    viewer = Viewer(LiveFrames())                        # a live run: frames come as it goes
    viewer.add_frame(frame_from_scene(scene))

A source of frames has ``len(source)``, ``source.frame(k)`` and ``source.times``.
"""
from __future__ import annotations

import contextlib
import threading
import time

import numpy as np

from .cameras import FOV, PRESETS, camera_pose
from .colors import FIELDS, field_values, legend_html, value_range
from .drawing import SceneDrawer
from .playback import Player


@contextlib.contextmanager
def quiet_viser():
    """Silence viser's banners (its address box, "Server stopped"): softsim prints the URL itself,
    and a notebook shows no console noise."""
    import rich

    console = rich.get_console()
    quiet, console.quiet = console.quiet, True
    try:
        yield
    finally:
        console.quiet = quiet


def start_server(host: str, port: int):
    """A quiet ``viser.ViserServer`` on ``host:port`` (z up)."""
    import viser

    with quiet_viser():
        server = viser.ViserServer(host=host, port=port, verbose=False)
    server.scene.set_up_direction("+z")
    return server


def stop_server(server):
    with quiet_viser():
        server.stop()


class LiveFrames:
    """A growing frame source (``softsim run --view``): :meth:`append` adds a frame."""

    def __init__(self, name: str = "live", kind: str | None = None):
        self.name = name
        #: "dynamic" (times in s), "static" (load steps) or None (unknown)
        self.kind = kind
        self._frames: list = []
        self._lock = threading.Lock()

    def __len__(self):
        return len(self._frames)

    @property
    def times(self):
        return [f.time for f in self._frames]

    def append(self, frame):
        with self._lock:
            self._frames.append(frame)

    def frame(self, k: int):
        return self._frames[k]


class Ranges:
    """Colour ranges (lo, hi) per field over every frame seen, growing as frames come."""

    def __init__(self):
        self.ranges: dict = {}

    def _grow(self, key, values):
        if values is None or not len(values):
            return
        lo, hi = value_range(values)
        old = self.ranges.get(key)
        self.ranges[key] = (lo, hi) if old is None else (min(old[0], lo), max(old[1], hi))

    def add(self, frame):
        for body in frame.bodies.values():
            for name in FIELDS:
                if not FIELDS[name].categorical:
                    self._grow(name, field_values(body, name)[0])
        if frame.cables is not None:
            self._grow("tension", frame.cables.values)
        if frame.cavities is not None and frame.cavities.values is not None:
            self._grow("pressure", frame.cavities.values)


class Viewer:
    """A viser server drawing ``source``'s frames, with playback, camera, colour-field controls.

    Parameters
    ----------
    source : frame source (see the module docstring)
    host, port : the address served (``port=0``: a free one; a busy port: the next free one)
    field : the initial colour field (a key of :data:`~.colors.FIELDS`)
    fps : playback speed, frames per second
    """

    def __init__(self, source, host: str = "127.0.0.1", port: int = 8080, field: str = "displacement",
                 fps: float = 10.0, title: str = "softsim"):
        if field not in FIELDS:
            raise ValueError(f"unknown colour field {field!r}; expected one of {sorted(FIELDS)}")
        self.source, self.field = source, field
        self.server = start_server(host, port)
        self.server.gui.configure_theme(control_width="medium", show_share_button=False,
                                        titlebar_content=None)
        self.server.gui.main_panel.dock_right()   # the 3-D view left of the controls, not under them
        self.drawer = SceneDrawer(self.server.scene)
        self.ranges = Ranges()
        self.bounds = None
        self._lock = threading.RLock()
        self.frames_drawn = 0
        self.player = Player(lambda: len(self.source), self._on_frame, fps=fps)
        self._build_gui(title)
        if len(self.source):
            self._first_draw()
        self.player.start()

    # ------------------------------------------------------------------ address
    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.port}/"

    # ------------------------------------------------------------------ GUI
    def _build_gui(self, title):
        gui = self.server.gui
        gui.add_markdown(f"**{title}** · {getattr(self.source, 'name', '')}")
        with gui.add_folder("Playback"):
            n = max(len(self.source), 1)
            self.time_slider = gui.add_slider("frame", min=0, max=max(n - 1, 1), step=1, initial_value=0,
                                              disabled=n < 2)
            self.time_label = gui.add_markdown("t = –")
            buttons = gui.add_button_group("", ["◀ step", "play", "step ▶"])
        with gui.add_folder("Camera"):
            cameras = gui.add_button_group("view", list(PRESETS))
        with gui.add_folder("Colour"):
            self.field_menu = gui.add_dropdown("body field", list(FIELDS), initial_value=self.field)
            self.legend = gui.add_html("")
            self.parts_legend = gui.add_html("")
        self.controls = gui   # where live controls (pause, actuator sliders) are added

        @self.time_slider.on_update
        def _(_event):
            self.player.seek(int(self.time_slider.value))

        @buttons.on_click
        def _(event):
            label = event.target.value
            if label == "play":
                self.player.pause() if self.player.playing else self.player.play()
            else:
                self.player.pause()
                self.player.step(-1 if label.startswith("◀") else 1)

        @cameras.on_click
        def _(event):
            self.set_camera(event.target.value)

        @self.field_menu.on_update
        def _(_event):
            self.set_field(self.field_menu.value)

    # ------------------------------------------------------------------ drawing
    def _first_draw(self):
        frame = self.source.frame(0)
        self.ranges.add(frame)
        self.bounds = self.source.bounds() if hasattr(self.source, "bounds") else frame.bounds()
        position, look_at, up = camera_pose("iso", *self.bounds)
        camera = self.server.initial_camera
        camera.fov, camera.up, camera.look_at, camera.position = FOV, up, look_at, position
        self._draw(0)
        self.first_frame_at = time.perf_counter()

    def _size(self) -> float:
        lo, hi = self.bounds if self.bounds is not None else (np.zeros(3), np.ones(3))
        return max(float(np.linalg.norm(hi - lo)), 1e-3)

    def _draw(self, k: int):
        with self._lock:
            frame = self.source.frame(k)
            self.ranges.add(frame)
            self.drawer.draw(frame, self.field, self.ranges.ranges, self._size())
            self.frames_drawn += 1
            if int(self.time_slider.value) != k:
                self.time_slider.value = k
            dynamic = getattr(self.source, "kind", None) == "dynamic"
            self.time_label.content = f"t = {frame.time:.6g} s" if dynamic else f"step {frame.time:.6g}"
            self._update_legend(frame)

    def _on_frame(self, k: int):
        self._draw(k)

    def _update_legend(self, frame):
        lo, hi = self.ranges.ranges.get(self.field, (0.0, 0.0))
        names = {}
        for body in frame.bodies.values():
            names.update(body.region_names)
            if FIELDS["region"].categorical and self.field == "region" and not names:
                names.update({int(r): f"region {int(r)}" for r in np.unique(body.cell_fields.get("region", [0]))})
        self.legend.content = legend_html(self.field, lo, hi, names)
        parts = []
        if frame.cables is not None:
            t = self.ranges.ranges.get("tension", (0.0, 0.0))
            parts.append(f"cables: tension {t[0]:.3g} … {t[1]:.3g} N (plasma)")
        if frame.cavities is not None:
            p = self.ranges.ranges.get("pressure", (0.0, 0.0))
            parts.append(f"cavity walls: pressure {p[0]:.4g} … {p[1]:.4g} Pa (cool → warm)")
        self.parts_legend.content = "<br>".join(f'<div style="font-size:12px">{p}</div>' for p in parts)

    def show_frame(self, k: int):
        """Make frame ``k`` current (what the time slider does)."""
        self.player.seek(k)

    def set_field(self, field: str):
        """Colour the bodies by ``field`` (a key of :data:`~.colors.FIELDS`) and redraw."""
        if field not in FIELDS:
            raise ValueError(f"unknown colour field {field!r}; expected one of {sorted(FIELDS)}")
        self.field = field
        if self.field_menu.value != field:
            self.field_menu.value = field
        if len(self.source):
            self._draw(self.player.index)

    def set_camera(self, preset: str):
        """Move every connected client's camera to ``preset`` (iso, top, side, front)."""
        if self.bounds is None:
            return
        position, look_at, up = camera_pose(preset, *self.bounds)
        for client in self.server.get_clients().values():
            with client.atomic():
                client.camera.fov = FOV
                client.camera.up_direction = up
                client.camera.look_at = look_at
                client.camera.position = position

    def add_frame(self, frame):
        """Append a frame to a live source and follow it (when the view is at the last frame)."""
        self.source.append(frame)
        n = len(self.source)
        self.time_slider.max = max(n - 1, 1)
        self.time_slider.disabled = n < 2
        if n == 1:
            self._first_draw()
        else:
            self.player.frame_added()

    def load_all(self):
        """Read every frame once (for colour ranges over the whole run), then redraw."""
        for k in range(len(self.source)):
            self.ranges.add(self.source.frame(k))
        if len(self.source):
            self._draw(self.player.index)

    # ------------------------------------------------------------------ life
    def wait(self):
        """Block until Ctrl-C (KeyboardInterrupt propagates after :meth:`stop`)."""
        try:
            while True:
                time.sleep(0.5)
        finally:
            self.stop()

    def stop(self):
        self.player.stop()
        stop_server(self.server)
