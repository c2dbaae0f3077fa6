"""render_surface: the boundary surface drawn in mm, coloured by the values it is given."""
import numpy as np
import pytest
from matplotlib import colormaps
from matplotlib.collections import PolyCollection
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from softsim.viz import render_surface
from softsim.viz.surface import new_figure


def surface_collection(fig):
    ax = fig.axes[0]
    (surface,) = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
    return surface


def face_colours(fig):
    """Face colours of the drawn surface in ``mesh.boundary_faces()`` order (the 3-D collection's own
    ``get_facecolor`` returns them depth-sorted for the current view)."""
    return PolyCollection.get_facecolor(surface_collection(fig))


def bent(mesh, amount=0.2):
    """Positions of ``mesh`` with z raised by ``amount * x**2`` (metres)."""
    p = mesh.vertices.copy()
    p[:, 2] += amount * p[:, 0] ** 2
    return p


def test_writes_png_of_the_figure_size(slab, tmp_path, read_frames, assert_not_blank):
    out = tmp_path / "sub" / "surface.png"
    render_surface(slab, bent(slab), path=out, figsize=(5.0, 4.0), dpi=80, title="bent slab")
    (image,) = read_frames(out)
    assert image.shape == (320, 400, 3)
    assert_not_blank(image)


def test_one_face_per_boundary_triangle_drawn_in_mm(slab):
    fig = render_surface(slab, bent(slab))
    surface = surface_collection(fig)
    assert len(surface.get_facecolor()) == len(slab.boundary_faces())
    ax = fig.axes[0]
    assert ax.get_xlim()[0] <= 0.0 and ax.get_xlim()[1] >= 40.0
    assert ax.get_ylim()[0] <= 0.0 and ax.get_ylim()[1] >= 10.0


def test_box_aspect_is_equal_in_millimetres(slab):
    ax = render_surface(slab).axes[0]
    x, y, z = ax.get_box_aspect()
    spans = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
    np.testing.assert_allclose([x / y, x / z], [spans[0] / spans[1], spans[0] / spans[2]], rtol=1e-6)
    assert x / y > 2.5  # a 40 x 10 mm slab is drawn long, not as a cube


def test_the_highest_face_value_gets_the_top_colour_of_the_map(slab):
    faces = slab.boundary_faces()
    values = np.zeros(len(faces))
    values[7] = 5.0
    fig = render_surface(slab, values=values, cmap="plasma", shading=False)
    colours = face_colours(fig)
    top, bottom = colormaps["plasma"](1.0), colormaps["plasma"](0.0)
    is_top = np.all(np.isclose(colours, top), axis=1)
    is_bottom = np.all(np.isclose(colours, bottom), axis=1)
    assert is_top.sum() == 1 and is_top[7]
    assert is_bottom.sum() == len(faces) - 1


def test_per_vertex_values_colour_each_face_by_its_corner_mean(slab):
    values = slab.vertices[:, 0] * 1e3  # x in mm
    fig = render_surface(slab, values=values, cmap="viridis", shading=False)
    face_mean = values[slab.boundary_faces()].mean(axis=1)
    expected = colormaps["viridis"]((face_mean - face_mean.min()) / np.ptp(face_mean))
    np.testing.assert_allclose(face_colours(fig), expected, atol=1e-12)


def test_default_colour_scale_is_displacement_in_mm(slab):
    positions = bent(slab)
    fig = render_surface(slab, positions)
    colorbar_axes = fig.axes[-1]
    lo, hi = sorted(colorbar_axes.get_ylim())
    displacement_mm = 1e3 * np.linalg.norm(positions - slab.vertices, axis=1)
    face_mean = displacement_mm[slab.boundary_faces()].mean(axis=1)
    assert lo == pytest.approx(face_mean.min(), abs=1e-9)
    assert hi == pytest.approx(face_mean.max(), rel=1e-9)
    assert hi == pytest.approx(0.2 * 0.04 ** 2 * 1e3, rel=0.2)  # ~0.32 mm at the far end


def test_rest_shape_overlay_draws_every_surface_edge(slab):
    fig = render_surface(slab, bent(slab), show_rest=True)
    fig.canvas.draw()  # a 3-D collection reports its (projected) segments once drawn
    (wire,) = [c for c in fig.axes[0].collections if isinstance(c, Line3DCollection)
               and not isinstance(c, Poly3DCollection)]
    faces = slab.boundary_faces()
    n_edges = len(np.unique(np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0))
    assert len(wire.get_segments()) == n_edges


def test_shading_darkens_but_keeps_the_hue_order(slab):
    values = np.arange(len(slab.boundary_faces()), dtype=float)
    flat = face_colours(render_surface(slab, values=values, shading=False))
    lit = face_colours(render_surface(slab, values=values, shading=True))
    brightness = lit[:, :3].sum(axis=1) / flat[:, :3].sum(axis=1)
    assert np.all(brightness <= 1.0 + 1e-12) and brightness.min() < 0.9  # some faces are turned away
    np.testing.assert_allclose(lit[:, :3] / brightness[:, None], flat[:, :3], atol=1e-9)  # same hue
    np.testing.assert_array_equal(lit[:, 3], flat[:, 3])


def test_draws_into_a_given_3d_axes(slab):
    fig = new_figure()
    ax = fig.add_subplot(projection="3d")
    assert render_surface(slab, ax=ax) is fig
    assert any(isinstance(c, Poly3DCollection) for c in ax.collections)


def test_rejects_a_2d_axes(slab):
    ax = new_figure().add_subplot()
    with pytest.raises(ValueError, match="3-D axes"):
        render_surface(slab, ax=ax)


def test_rejects_positions_of_the_wrong_shape(slab):
    with pytest.raises(ValueError, match=r"shape \(54, 3\)"):
        render_surface(slab, np.zeros((5, 3)))


def test_rejects_non_finite_positions(slab):
    positions = slab.vertices.copy()
    positions[3, 1] = np.nan
    with pytest.raises(ValueError, match="1 non-finite"):
        render_surface(slab, positions)


def test_rejects_values_of_the_wrong_length(slab):
    with pytest.raises(ValueError, match="per vertex"):
        render_surface(slab, values=np.ones(slab.n_vertices + 1))
