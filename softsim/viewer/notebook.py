"""The viewer inline in Jupyter: :func:`show` returns an object that displays itself as the viewer's
web client, embedded (an ``<iframe srcdoc>``: it needs no server once made, and works offline).

    from softsim.viewer import show
    show(scene)              # the scene now (or scene.show())
    show("out/finger")       # a run folder, played back (the embedded client's timeline)
    show([frame0, frame1])   # frames made with frame_from_scene while stepping
"""
from __future__ import annotations

import html as html_module
from pathlib import Path

from .cameras import FOV, camera_pose
from .drawing import SceneDrawer


class Inline:
    """A self-contained viewer page (``.html``) that Jupyter displays inline (``_repr_html_``)."""

    def __init__(self, page: str, height: int = 480, frames: int = 1):
        self.html, self.height, self.frames = page, int(height), int(frames)

    def _repr_html_(self) -> str:
        return (f'<iframe srcdoc="{html_module.escape(self.html, quote=True)}" width="100%" '
                f'height="{self.height}" style="border:1px solid #ddd"></iframe>')

    def save(self, path) -> Path:
        """Write the page to ``path`` (open it in any browser)."""
        path = Path(path)
        path.write_text(self.html, encoding="utf-8")
        return path


def frames_of(source) -> list:
    """The frames of a Scene (its state now), a run folder / ``.pvd`` / trajectory path, a frame
    source, a Frame or a list of Frames."""
    from .frames import Frame

    if isinstance(source, Frame):
        return [source]
    if isinstance(source, (list, tuple)):
        if not source or not all(isinstance(f, Frame) for f in source):
            raise ValueError("show() needs a non-empty list of viewer Frames")
        return list(source)
    if isinstance(source, (str, Path)):
        from .sources import open_run
        source = open_run(source)
    if hasattr(source, "frame") and hasattr(source, "__len__"):
        return [source.frame(k) for k in range(len(source))]
    if hasattr(source, "body") and hasattr(source, "components"):
        from .scene_frame import frame_from_scene
        return [frame_from_scene(source)]
    raise TypeError(f"show() takes a Scene, a run folder, frames or a frame source, got {type(source).__name__}")


def show(source, height: int = 480, field: str = "displacement", fps: float = 10.0,
         max_frames: int = 50) -> Inline:
    """An inline viewer of ``source`` (see :func:`frames_of`), bodies coloured by ``field``;
    several frames play back at ``fps`` frames per second (at most ``max_frames`` of them, evenly
    spaced, the last included: each is stored in the page)."""
    from .server import Ranges, start_server, stop_server

    frames = frames_of(source)
    if len(frames) > max_frames:
        keep = sorted({round(i * (len(frames) - 1) / (max_frames - 1)) for i in range(max_frames)})
        frames = [frames[i] for i in keep]
    ranges = Ranges()
    for f in frames:
        ranges.add(f)
    server = start_server("127.0.0.1", 0)
    try:
        lo, hi = frames[0].bounds()
        position, look_at, up = camera_pose("iso", lo, hi)
        camera = server.initial_camera
        camera.fov, camera.up, camera.look_at, camera.position = FOV, up, look_at, position
        size = max(float(((hi - lo) ** 2).sum() ** 0.5), 1e-3)
        groups = []
        for k, frame in enumerate(frames):    # every frame drawn once, shown in turn (no reloads)
            groups.append(server.scene.add_frame(f"/frame_{k}", show_axes=False, visible=k == 0))
            SceneDrawer(server.scene, prefix=f"/frame_{k}").draw(frame, field, ranges.ranges, size)
        serializer = server.get_scene_serializer()
        for k in range(1, len(frames)):
            serializer.insert_sleep(1.0 / fps)
            groups[k - 1].visible, groups[k].visible = False, True
        page = serializer.as_html()
    finally:
        stop_server(server)
    return Inline(page, height, len(frames))
