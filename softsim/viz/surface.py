"""The deformed boundary surface of a tet mesh as a headless matplotlib picture.

Positions come in metres (SI, like everything inside softsim); the axes are drawn in millimetres.
Figures are plain :class:`matplotlib.figure.Figure` objects on an Agg canvas, so nothing here
touches pyplot or the user's global backend. A quadratic mesh's surface is drawn through every
node: each 6-node boundary triangle is split into 4 flat triangles (:func:`display_faces`), so
curved (snapped) boundaries and bent elements show their curvature.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from ..units import m_to_mm

AMBIENT_LIGHT = 0.45  #: brightness of a face seen edge-on to the light (1 = no shading)
COLORBAR_3D = {"shrink": 0.6, "pad": 0.18}  #: colour bar beside a 3-D axes, clear of its z labels


# ------------------------------------------------------------------ figures
def new_figure(figsize=(6.4, 4.8), dpi=100) -> Figure:
    """A figure on its own Agg canvas (``figsize`` in inches; the PNG is ``figsize * dpi`` pixels)."""
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path) -> Path:
    """Write ``fig`` to ``path`` (format from the extension) at the figure's own size and dpi."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=fig.dpi)
    return path


# ------------------------------------------------------------------ input checks
def checked_positions(mesh, positions, name="positions") -> np.ndarray:
    """``positions`` as a float (n, 3) array in metres (the rest positions when ``None``)."""
    if positions is None:
        return np.asarray(mesh.vertices, dtype=float)
    p = np.asarray(positions, dtype=float)
    if p.shape != (mesh.n_vertices, 3):
        raise ValueError(f"{name} must have shape ({mesh.n_vertices}, 3) (one 3-D point per mesh vertex, "
                         f"metres), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} contain {int(np.count_nonzero(~np.isfinite(p)))} non-finite entries")
    return p


def displacement_mm(mesh, positions) -> np.ndarray:
    """Per-vertex displacement magnitude ``|positions - rest|`` in mm, shape (n,)."""
    return m_to_mm(np.linalg.norm(positions - mesh.vertices, axis=1))


def display_faces(mesh) -> tuple[np.ndarray, np.ndarray]:
    """The flat triangles that draw ``mesh``'s boundary, and the boundary face of each.

    Returns
    -------
    triangles : (t, 3) int array
        ``mesh.boundary_faces()`` for a linear mesh; for a quadratic one each 6-node boundary
        triangle ``(a, b, c, ab, bc, ca)`` split into ``(a, ab, ca)``, ``(ab, b, bc)``,
        ``(ca, bc, c)``, ``(ab, bc, ca)`` (same orientation, outward), so t = 4 f.
    parent : (t,) int array
        Index of each triangle's face in ``mesh.boundary_faces()``.
    """
    if getattr(mesh, "order", 1) == 1:
        faces = mesh.boundary_faces()
        return faces, np.arange(len(faces))
    six = mesh.boundary_faces_quadratic()
    split = six[:, [[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]]]  # (f, 4, 3)
    return split.reshape(-1, 3), np.repeat(np.arange(len(six)), 4)


def display_face_values(values, faces: np.ndarray, triangles: np.ndarray, parent: np.ndarray, n_vertices: int,
                        name="values") -> np.ndarray:
    """Per-triangle scalars of :func:`display_faces`' triangles from per-vertex ``values`` (n,)
    -- the mean over each triangle's nodes -- or per-boundary-face ``values`` (f,) (each face's
    value on its triangles); checked as :func:`face_values`."""
    per_face = face_values(values, faces, n_vertices, name)
    if len(np.ravel(values)) == n_vertices:
        return np.asarray(values, dtype=float)[triangles].mean(axis=1)
    return per_face[parent]


def face_values(values, faces: np.ndarray, n_vertices: int, name="values") -> np.ndarray:
    """Per-face scalars from per-vertex ``values`` (n,) -- the mean over each face's corners -- or
    from per-face ``values`` (f,) as given. A length equal to both counts is read per vertex."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or len(v) not in (n_vertices, len(faces)):
        raise ValueError(f"{name} must be per vertex ({n_vertices},) or per boundary face ({len(faces)},), "
                         f"got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} contain {int(np.count_nonzero(~np.isfinite(v)))} non-finite entries")
    return v[faces].mean(axis=1) if len(v) == n_vertices else v


def color_norm(values, vmin=None, vmax=None) -> Normalize:
    """Linear colour scale over ``values`` (or the given limits); widened when all values are equal."""
    lo = float(np.min(values)) if vmin is None else float(vmin)
    hi = float(np.max(values)) if vmax is None else float(vmax)
    if hi < lo or (hi == lo and vmin is not None and vmax is not None):
        raise ValueError(f"vmax ({hi}) must exceed vmin ({lo})")
    if hi == lo:  # one value everywhere (e.g. the rest shape): the bottom colour of the map
        hi = lo + max(abs(lo), 1.0) * 1e-6
    return Normalize(lo, hi)


# ------------------------------------------------------------------ geometry
def face_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals (f, 3) of the triangles ``faces`` over ``points`` (zero for degenerate faces)."""
    tri = points[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def view_direction(elev: float, azim: float) -> np.ndarray:
    """Unit vector from the scene towards a viewer at ``elev``, ``azim`` degrees (mplot3d convention)."""
    e, a = np.deg2rad(elev), np.deg2rad(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def shade(rgba: np.ndarray, normals: np.ndarray, light: np.ndarray, ambient=AMBIENT_LIGHT) -> np.ndarray:
    """Scale the RGB of ``rgba`` (f, 4) by ``ambient + (1 - ambient) |n . light|`` (alpha unchanged)."""
    light = np.asarray(light, float) / np.linalg.norm(light)
    intensity = ambient + (1.0 - ambient) * np.abs(normals @ light)
    out = rgba.copy()
    out[:, :3] *= intensity[:, None]
    return out


def surface_edges(faces: np.ndarray) -> np.ndarray:
    """Unique undirected edges (e, 2) of the triangles ``faces``."""
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    return np.unique(e, axis=0)


def set_equal_aspect_3d(ax, lo, hi, margin=0.03):
    """Axis limits ``[lo, hi]`` (3-vectors, display units) padded by ``margin`` of the largest span,
    and a box aspect proportional to the spans so a millimetre is equally long along every axis."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    span = hi - lo
    pad = margin * max(float(span.max()), 1e-12)
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo)
    share = (hi - lo) / (hi - lo).max()  # fewer ticks on short axes so their labels do not overlap
    for axis, fraction in zip("xyz", share):
        ax.locator_params(axis=axis, nbins=max(2, int(round(6 * fraction))))


def _axes_3d(ax, figsize, dpi):
    if ax is None:
        fig = new_figure(figsize, dpi)
        return fig, fig.add_subplot(projection="3d")
    if not isinstance(ax, Axes3D):
        raise ValueError(f"ax must be a 3-D axes (projection='3d'), got {type(ax).__name__}")
    return ax.figure, ax


# ------------------------------------------------------------------ the picture
def render_surface(mesh, positions=None, values=None, *, ax=None, path=None, title=None, cmap="viridis",
                   label="displacement [mm]", elev=25, azim=-60, show_rest=False, shading=True,
                   edges=True, vmin=None, vmax=None, figsize=(6.4, 4.8), dpi=100) -> Figure:
    """Draw the boundary surface of ``mesh`` at ``positions``, coloured by ``values``.

    Parameters
    ----------
    mesh : softsim.mesh.TetMesh
        Its ``vertices`` are the rest positions in metres.
    positions : (n, 3) array, optional
        Current vertex positions in metres; the rest positions by default.
    values : (n,) or (f,) array, optional
        A scalar per vertex (faces get the mean of their corners; a quadratic mesh's 4 triangles
        per face the mean of their nodes) or per boundary face (``mesh.boundary_faces()`` order),
        in whatever unit ``label`` names. By default the displacement magnitude
        ``|positions - rest|`` in mm.
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Draw into this axes (its figure gets the colour bar); a new figure otherwise.
    path : str or Path, optional
        Write a PNG (or any format matplotlib knows from the extension) of ``figsize * dpi`` pixels.
    title, cmap, label : str
        Axes title, colour map name, colour-bar label.
    elev, azim : float
        View angles in degrees.
    show_rest : bool
        Overlay the rest shape's surface edges as a translucent grey wireframe.
    shading : bool
        Darken faces turned away from a light at the viewer (the colour bar stays unshaded).
    edges : bool
        Draw thin translucent triangle edges.
    vmin, vmax : float, optional
        Colour scale limits (default: the range of the values).

    Returns
    -------
    matplotlib.figure.Figure
    """
    positions = checked_positions(mesh, positions)
    boundary = mesh.boundary_faces()
    faces, parent = display_faces(mesh)
    if values is None:
        values = displacement_mm(mesh, positions)
    per_face = display_face_values(values, boundary, faces, parent, mesh.n_vertices)
    norm = color_norm(per_face, vmin, vmax)
    colormap = colormaps[cmap]

    points_mm = m_to_mm(positions)
    rgba = colormap(norm(per_face))
    if shading:
        rgba = shade(rgba, face_normals(points_mm, faces), view_direction(elev + 20.0, azim - 30.0))

    fig, ax = _axes_3d(ax, figsize, dpi)
    surface = Poly3DCollection(points_mm[faces], facecolors=rgba,
                               edgecolors=(0, 0, 0, 0.15) if edges else "none", linewidths=0.2)
    ax.add_collection3d(surface)

    lo, hi = points_mm.min(axis=0), points_mm.max(axis=0)
    if show_rest:
        rest_mm = m_to_mm(mesh.vertices)
        ax.add_collection3d(Line3DCollection(rest_mm[surface_edges(faces)], colors=(0.4, 0.4, 0.4, 0.25),
                                             linewidths=0.3))
        lo, hi = np.minimum(lo, rest_mm.min(axis=0)), np.maximum(hi, rest_mm.max(axis=0))
    set_equal_aspect_3d(ax, lo, hi)
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    if title:
        ax.set_title(title)
    fig.colorbar(ScalarMappable(norm=norm, cmap=colormap), ax=ax, label=label, **COLORBAR_3D)
    if path is not None:
        save_figure(fig, path)
    return fig
