"""A scene as one headless 3-D picture: the deformed body with everything its components draw
in the output files (:mod:`softsim.io.parts`): obstacles and the floor as shaded translucent
surfaces, cables as red polylines seen through the body, cavity walls when asked for.

    render_scene(scene, path="finger_obstacle.png", title="finger pressing on a block")

The body and the obstacles are one polygon collection, so matplotlib's painter's algorithm orders
their faces together (obstacle triangles are split finely enough for it); the floor, seen from its
free side, is drawn first, under everything (the body never goes through it), its square cut to
the body's footprint plus a margin. Positions in metres, axes
in millimetres, as :func:`~softsim.viz.surface.render_surface`.
"""
from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from ..units import m_to_mm
from .surface import (COLORBAR_3D, _axes_3d, checked_positions, color_norm, display_face_values, display_faces,
                      displacement_mm, face_normals, save_figure, set_equal_aspect_3d, shade, view_direction)

#: Face colours (RGBA) of the parts drawn beside the body.
PART_COLORS = {"obstacles": (0.80, 0.52, 0.36, 0.80), "floor": (0.62, 0.62, 0.62, 0.55),
               "cavities": (0.30, 0.55, 0.95, 0.90)}
CABLE_COLOR = (0.85, 0.05, 0.05, 0.95)
FLOOR_MARGIN = 0.3    #: the floor square: the body's footprint plus this fraction of its size on each side


def subdivide(triangles: np.ndarray, n: int) -> np.ndarray:
    """Each triangle (t, 3, 3) split into n² similar ones, (t n², 3, 3)."""
    if n <= 1:
        return triangles
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    up = np.stack([(i, j), (i + 1, j), (i, j + 1)], axis=-1)[:, i + j < n]           # (2, k, 3)
    down = np.stack([(i + 1, j), (i + 1, j + 1), (i, j + 1)], axis=-1)[:, i + j < n - 1]
    ij = np.concatenate([up, down], axis=1) / n                                       # (2, n², 3)
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    return (a[:, None, None] + (b - a)[:, None, None] * ij[0][None, :, :, None]
            + (c - a)[:, None, None] * ij[1][None, :, :, None]).reshape(-1, 3, 3)


def _floor_square(points, body):
    """The floor piece's square (4 corners around its centre) cut to the body's footprint plus margin."""
    centre = points.mean(axis=0)
    e1, e2 = points[1] - points[0], points[3] - points[0]
    e1, e2 = e1 / np.linalg.norm(e1), e2 / np.linalg.norm(e2)
    s1, s2 = (body - centre) @ e1, (body - centre) @ e2
    margin = FLOOR_MARGIN * float(np.ptp(body, axis=0).max())
    lo1, hi1, lo2, hi2 = s1.min() - margin, s1.max() + margin, s2.min() - margin, s2.max() + margin
    return np.array([centre + a * e1 + b * e2 for a, b in ((lo1, lo2), (hi1, lo2), (hi1, hi2), (lo1, hi2))])


def _part_triangles(piece, body_mm, cell_mm):
    """Display triangles (mm) of an obstacle / floor / cavity piece, split to about ``cell_mm``."""
    points = m_to_mm(piece.points)
    if piece.part == "floor" and len(points) == 4:
        points = _floor_square(points, body_mm)
    tri = points[piece.cells]
    edge = float(np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1).max()) if len(tri) else 0.0
    return subdivide(tri, int(np.clip(np.ceil(edge / max(cell_mm, 1e-9)), 1, 48)))


def render_scene(scene, positions=None, values=None, *, pieces=None, ax=None, path=None, title=None,
                 cmap="viridis", label="displacement [mm]", elev=25, azim=-60, cavities=False, body_alpha=1.0,
                 show_rest=False, vmin=None, vmax=None, figsize=(6.4, 4.8), dpi=100):
    """Draw ``scene``'s body at ``positions`` (default: the current ones) with its components.

    Parameters
    ----------
    scene : Scene
        Its body's mesh is drawn; its components' :meth:`output_geometry` gives the rest.
    positions : (n, 3) array, optional
        Vertex positions in m (default ``scene.body.positions``).
    values : (n,) or (f,) array, optional
        Colours of the body, as :func:`~softsim.viz.surface.render_surface` (default: the
        displacement magnitude in mm).
    pieces : list of :class:`~softsim.io.parts.OutputPiece`, optional
        What to draw beside the body (default: the scene's components' at ``positions``).
    cavities : bool
        Draw the cavity walls too (inside the body: give ``body_alpha`` < 1 to see them).
    body_alpha : float
        Opacity of the body's faces (1: opaque).
    show_rest : bool
        Overlay the rest shape's surface edges as a translucent grey wireframe.
    ax, path, title, cmap, label, elev, azim, vmin, vmax, figsize, dpi
        As :func:`~softsim.viz.surface.render_surface`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..io.parts import component_pieces

    mesh = scene.body.mesh
    positions = checked_positions(mesh, scene.body.positions if positions is None else positions)
    if pieces is None:
        pieces = component_pieces(scene.components, positions)
    faces, parent = display_faces(mesh)
    if values is None:
        values = displacement_mm(mesh, positions)
    per_face = display_face_values(values, mesh.boundary_faces(), faces, parent, mesh.n_vertices)
    norm = color_norm(per_face, vmin, vmax)
    colormap = colormaps[cmap]
    light = view_direction(elev + 20.0, azim - 30.0)

    body_mm = m_to_mm(positions)
    polygons = [body_mm[faces]]
    colors = [shade(colormap(norm(per_face)), face_normals(body_mm, faces), light)]
    colors[0][:, 3] = body_alpha
    edge_colors = [np.tile((0, 0, 0, 0.15), (len(faces), 1))]
    cell_mm = 3.0 * float(np.median(np.linalg.norm(polygons[0][:, 1] - polygons[0][:, 0], axis=1)))
    lo, hi = body_mm.min(axis=0), body_mm.max(axis=0)
    cables, under = [], []
    view = view_direction(elev, azim)
    for piece in pieces:
        if piece.part == "cables":
            cables.append(m_to_mm(piece.points)[piece.cells])
            continue
        if piece.part == "cavities" and not cavities:
            continue
        tri = _part_triangles(piece, body_mm, cell_mm)
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
        rgba = shade(np.tile(PART_COLORS[piece.part], (len(tri), 1)), normals, light)
        if piece.part == "floor" and np.all(normals @ view > 0):     # seen from its free side: under all
            under.append((tri, rgba))
        else:
            polygons.append(tri)
            colors.append(rgba)
            edge_colors.append(np.zeros((len(tri), 4)))
        lo, hi = np.minimum(lo, tri.reshape(-1, 3).min(axis=0)), np.maximum(hi, tri.reshape(-1, 3).max(axis=0))

    fig, ax = _axes_3d(ax, figsize, dpi)
    ax.computed_zorder = False           # drawn in the order added: floor, surfaces, cables (seen through the body)
    for tri, rgba in under:
        ax.add_collection3d(Poly3DCollection(tri, facecolors=rgba, edgecolors="none"))
    ax.add_collection3d(Poly3DCollection(np.concatenate(polygons), facecolors=np.concatenate(colors),
                                         edgecolors=np.concatenate(edge_colors), linewidths=0.2))
    if show_rest:
        from .surface import surface_edges
        rest_mm = m_to_mm(mesh.vertices)
        ax.add_collection3d(Line3DCollection(rest_mm[surface_edges(faces)], colors=(0.4, 0.4, 0.4, 0.3),
                                             linewidths=0.3))
        lo, hi = np.minimum(lo, rest_mm.min(axis=0)), np.maximum(hi, rest_mm.max(axis=0))
    if cables:
        ax.add_collection3d(Line3DCollection(np.concatenate(cables), colors=[CABLE_COLOR], linewidths=1.6))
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
