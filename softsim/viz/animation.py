"""A gait (or any motion of a tet mesh) as an animated GIF or MP4, rendered headless.

One figure is drawn once and its surface collection updated per frame, with axis limits and the
colour scale fixed over the whole sequence so the motion is visible. GIFs use matplotlib's
Pillow writer; MP4 uses matplotlib's ffmpeg writer with the ffmpeg executable bundled by the
``imageio-ffmpeg`` package (a dependency, so MP4 works right after ``pip install``), or an
``ffmpeg`` on the PATH when that package is absent.
"""
from __future__ import annotations

import contextlib
import shutil
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib import colormaps
from matplotlib.animation import FFMpegWriter, PillowWriter
from matplotlib.cm import ScalarMappable
from matplotlib.collections import PolyCollection
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from ..errors import ConfigError
from ..units import m_to_mm
from .surface import (COLORBAR_3D, color_norm, display_faces, face_normals, new_figure, set_equal_aspect_3d,
                      shade, view_direction)

VIEWS = ("3d", "top", "top+3d")
TOP_LIGHT = np.array([0.3, -0.4, 1.0])  #: light direction of the top view (mostly from above)
EDGE_COLOR = (0, 0, 0, 0.15)


def checked_frames(mesh, frames) -> np.ndarray:
    """``frames`` as a finite float (T, n, 3) array of vertex positions in metres, T >= 1."""
    f = np.asarray(frames, dtype=float)
    if f.ndim != 3 or f.shape[1:] != (mesh.n_vertices, 3) or len(f) == 0:
        raise ValueError(f"frames must be a non-empty sequence of ({mesh.n_vertices}, 3) position arrays "
                         f"(metres), got an array of shape {f.shape}")
    bad = ~np.all(np.isfinite(f), axis=(1, 2))
    if bad.any():
        raise ValueError(f"frames {np.flatnonzero(bad)[:5].tolist()} contain non-finite positions")
    return f


def frame_face_values(mesh, frames, faces, values, triangles=None, parent=None) -> np.ndarray:
    """Per-face scalars for every frame, shape (T, f) -- (T, t) over ``triangles`` when given.

    ``values`` may be ``None`` (displacement from rest in mm), one array for all frames ((n,) per
    vertex or (f,) per face of ``faces``), or one per frame ((T, n) or (T, f)). Per-vertex values
    become the mean over each face's corners (over each triangle's nodes); with ``triangles``
    (the drawn triangles of :func:`~softsim.viz.surface.display_faces`) and ``parent`` (the face
    of each), per-face values go to every triangle of their face.
    """
    n_frames, n_vertices, n_faces = len(frames), mesh.n_vertices, len(faces)
    if values is None:
        v = m_to_mm(np.linalg.norm(frames - mesh.vertices[None], axis=2))
    else:
        v = np.asarray(values, dtype=float)
        if v.ndim == 1:
            v = np.broadcast_to(v, (n_frames, len(v)))
        if v.ndim != 2 or len(v) != n_frames or v.shape[1] not in (n_vertices, n_faces):
            raise ValueError(f"values must have shape ({n_vertices},), ({n_faces},), ({n_frames}, {n_vertices}) or "
                             f"({n_frames}, {n_faces}) (per vertex or boundary face, for all or each frame), "
                             f"got {np.shape(values)}")
        if not np.all(np.isfinite(v)):
            raise ValueError("values contain non-finite entries")
    if triangles is not None:
        return v[:, triangles].mean(axis=2) if v.shape[1] == n_vertices else np.asarray(v)[:, parent]
    return v[:, faces].mean(axis=2) if v.shape[1] == n_vertices else np.asarray(v)


def display_bounds(frames_mm, bounds) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` 3-vectors in mm: the given ``bounds`` (metres, shape (2, 3) or (2, 2) for x-y only,
    z then taken from the frames) or the range of all frames."""
    lo, hi = frames_mm.min(axis=(0, 1)), frames_mm.max(axis=(0, 1))
    if bounds is None:
        return lo, hi
    b = np.asarray(bounds, dtype=float)
    if b.shape not in ((2, 3), (2, 2)) or not np.all(np.isfinite(b)) or np.any(b[1] <= b[0]):
        raise ValueError(f"bounds must be (lo, hi) corners in metres, shape (2, 3) or (2, 2), with hi > lo; "
                         f"got {b.tolist() if b.size <= 6 else b.shape}")
    b_mm = m_to_mm(b)
    d = b_mm.shape[1]
    lo[:d], hi[:d] = b_mm[0], b_mm[1]
    return lo, hi


def ffmpeg_executable() -> str | None:
    """Path of the ffmpeg executable MP4 output uses, or ``None`` if there is none.

    The binary bundled with ``imageio-ffmpeg`` (which also honours ``$IMAGEIO_FFMPEG_EXE``), else
    an ``ffmpeg`` on the PATH.
    """
    try:
        import imageio_ffmpeg
        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return shutil.which("ffmpeg")


def movie_writer(path: Path, fps: float):
    """``(writer, context)`` for ``path``'s extension (``.gif`` or ``.mp4``): the matplotlib movie
    writer and the rcParams context to save under (it points matplotlib at the ffmpeg to use)."""
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return PillowWriter(fps=fps), contextlib.nullcontext()
    if suffix == ".mp4":
        exe = ffmpeg_executable()
        if exe is None:
            raise ConfigError(f"cannot write {path}: MP4 needs ffmpeg and none was found (install the "
                              f"'imageio-ffmpeg' package, a softsim dependency, or put ffmpeg on the PATH); "
                              f"or write a .gif instead")
        return FFMpegWriter(fps=fps), matplotlib.rc_context({"animation.ffmpeg_path": exe})
    raise ValueError(f"cannot write an animation to {path}: the extension must be .gif or .mp4")


class _SurfaceView3D:
    """A 3-D axes holding the boundary surface; ``update`` redraws it at new positions."""

    def __init__(self, fig, faces, lo, hi, elev, azim, shading, position=111, follow=None):
        self.faces, self.shading, self.follow = faces, shading, follow
        self.light = view_direction(elev + 20.0, azim - 30.0)
        self.ax = fig.add_subplot(position, projection="3d")
        self.surface = Poly3DCollection(np.zeros((0, 3, 3)), edgecolors=EDGE_COLOR, linewidths=0.2)
        self.ax.add_collection3d(self.surface)
        set_equal_aspect_3d(self.ax, lo, hi)
        self.ax.view_init(elev=elev, azim=azim)
        self.ax.set_xlabel("x [mm]")
        self.ax.set_ylabel("y [mm]")
        self.ax.set_zlabel("z [mm]")

    def update(self, points_mm, rgba):
        if self.shading:
            rgba = shade(rgba, face_normals(points_mm, self.faces), self.light)
        self.surface.set_verts(points_mm[self.faces])
        self.surface.set_facecolor(rgba)
        if self.follow is not None:       # a close-up that follows the body: the same span, centred on it
            centre = 0.5 * (points_mm.min(axis=0) + points_mm.max(axis=0))
            set_equal_aspect_3d(self.ax, centre - 0.5 * self.follow, centre + 0.5 * self.follow, margin=0.0)


class _SurfaceViewTop:
    """The x-y plane seen from above: upward-facing boundary triangles, lowest drawn first."""

    def __init__(self, fig, faces, lo, hi, shading, position=111):
        self.faces, self.shading = faces, shading
        self.ax = fig.add_subplot(position)
        self.surface = PolyCollection(np.zeros((0, 3, 2)), edgecolors=EDGE_COLOR, linewidths=0.2)
        self.ax.add_collection(self.surface)
        pad = 0.03 * float((hi[:2] - lo[:2]).max())
        self.ax.set_xlim(lo[0] - pad, hi[0] + pad)
        self.ax.set_ylim(lo[1] - pad, hi[1] + pad)
        self.ax.set_aspect("equal", adjustable="box")
        self.ax.set_xlabel("x [mm]")
        self.ax.set_ylabel("y [mm]")
        self.ax.grid(True, alpha=0.3)

    def update(self, points_mm, rgba):
        normals = face_normals(points_mm, self.faces)
        tri = points_mm[self.faces]
        visible = np.flatnonzero(normals[:, 2] > 0.0)
        visible = visible[np.argsort(tri[visible, :, 2].mean(axis=1), kind="stable")]
        if self.shading:
            rgba = shade(rgba, normals, TOP_LIGHT)
        self.surface.set_verts(tri[visible, :, :2])
        self.surface.set_facecolor(rgba[visible])


class _TopAnd3D:
    """The top view of the whole motion beside a 3-D close-up that follows the body (``span``:
    the close-up's size in mm)."""

    def __init__(self, fig, faces, lo, hi, elev, azim, shading, span):
        self.top = _SurfaceViewTop(fig, faces, lo, hi, shading, position=121)
        self.close = _SurfaceView3D(fig, faces, lo, hi, elev, azim, shading, position=122, follow=span)
        self.ax = self.close.ax

    def update(self, points_mm, rgba):
        self.top.update(points_mm, rgba)
        self.close.update(points_mm, rgba)


def render_gait_animation(mesh, frames, path, *, values=None, fps=10, titles=None, view="3d", bounds=None,
                          cmap="viridis", label="displacement [mm]", vmin=None, vmax=None, elev=25, azim=-60,
                          shading=True, figsize=(6.4, 4.8), dpi=100) -> Path:
    """Write an animation of ``mesh``'s boundary surface moving through ``frames``.

    Parameters
    ----------
    mesh : softsim.mesh.TetMesh
        Rest positions in metres.
    frames : sequence of (n, 3) arrays or (T, n, 3) array
        Vertex positions in metres, one set per frame.
    path : str or Path
        ``.gif`` (Pillow) or ``.mp4`` (H.264 through the ffmpeg bundled by ``imageio-ffmpeg``; if
        no ffmpeg can be found, a :class:`~softsim.errors.ConfigError` saying so).
    values : array, optional
        Colour scalars: (n,) / (f,) for all frames or (T, n) / (T, f) per frame, per vertex or per
        boundary face (``mesh.boundary_faces()`` order). Default: displacement from rest in mm (rigid motion included). The colour
        scale is fixed over all frames (or ``vmin``/``vmax``).
    fps : float
        Frames per second.
    titles : sequence of str, optional
        One title per frame (default ``"frame i / T"``).
    view : {"3d", "top", "top+3d"}
        Perspective 3-D view, the x-y plane from above (walking and turning read best there), or
        both: the top view of the whole motion beside a 3-D close-up that follows the body (its
        bending and lifting read there); give it a wide ``figsize``.
    bounds : (2, 3) or (2, 2) array, optional
        Fixed ``(lo, hi)`` axis corners in metres; by default the range over all frames.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    if view not in VIEWS:
        raise ValueError(f"view must be one of {VIEWS}, got {view!r}")
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    path = Path(path)
    writer, context = movie_writer(path, fps)
    frames = checked_frames(mesh, frames)
    if titles is None:
        titles = [f"frame {i + 1} / {len(frames)}" for i in range(len(frames))]
    elif len(titles) != len(frames):
        raise ValueError(f"titles must have one entry per frame ({len(frames)}), got {len(titles)}")

    faces, parent = display_faces(mesh)  # 4 flat triangles per 6-node face of a quadratic mesh
    per_face = frame_face_values(mesh, frames, mesh.boundary_faces(), values, faces, parent)
    norm = color_norm(per_face, vmin, vmax)
    colormap = colormaps[cmap]
    frames_mm = m_to_mm(frames)
    lo, hi = display_bounds(frames_mm, bounds)

    fig = new_figure(figsize, dpi)
    if view == "top+3d":
        span = 1.1 * (frames_mm.max(axis=1) - frames_mm.min(axis=1)).max(axis=0)
        scene = _TopAnd3D(fig, faces, lo, hi, elev, azim, shading, span)
    else:
        scene = (_SurfaceView3D(fig, faces, lo, hi, elev, azim, shading) if view == "3d"
                 else _SurfaceViewTop(fig, faces, lo, hi, shading))
    fig.colorbar(ScalarMappable(norm=norm, cmap=colormap), ax=scene.ax, label=label,
                 **(COLORBAR_3D if view != "top" else {"shrink": 0.8}))

    path.parent.mkdir(parents=True, exist_ok=True)
    with context, writer.saving(fig, str(path), dpi=fig.dpi):
        for points_mm, face_vals, title in zip(frames_mm, per_face, titles):
            scene.update(points_mm, colormap(norm(face_vals)))
            scene.ax.set_title(title)
            writer.grab_frame()
    return path
