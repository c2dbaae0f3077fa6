"""Colour fields: which value each drawn corner gets and its colour (vectorised lookups)."""
import numpy as np
import pytest

from softsim.viewer.colors import (BODY_RGB, CATEGORY_RGB, categorical, colorize, corner_colors, field_values,
                                   format_value, legend_html, lookup_table)
from softsim.viewer.frames import Body, boundary_of

# one tet, positively oriented, and one displaced vertex
REST = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
TETS = np.array([[0, 1, 2, 3]])


def body(displacement=None, **cells):
    d = np.zeros((4, 3)) if displacement is None else displacement
    return Body(REST, d, TETS, cell_fields=cells)


def test_colorize_maps_the_range_ends_to_the_colour_map_ends_and_clips_outside():
    table = lookup_table("viridis")
    rgb = colorize([0.0, 10.0, -5.0, 20.0, 5.0], 0.0, 10.0)
    assert (rgb[0] == table[0]).all() and (rgb[1] == table[-1]).all()
    assert (rgb[2] == table[0]).all() and (rgb[3] == table[-1]).all()
    assert (rgb[4] == table[128]).all()       # the middle: (0.5 * 255 + 0.5) -> 128


def test_colorize_gives_nan_grey_and_an_empty_range_the_low_end():
    rgb = colorize([np.nan, 3.0], 3.0, 3.0)
    assert tuple(rgb[0]) == (128, 128, 128)
    assert (rgb[1] == lookup_table("viridis")[0]).all()


def test_categories_cycle_through_ten_colours():
    assert (categorical([0, 1, 10, 11]) == CATEGORY_RGB[[0, 1, 0, 1]]).all()


def test_displacement_is_the_vertex_magnitude():
    d = np.zeros((4, 3))
    d[3] = (0.003, 0.0, 0.004)
    values, where = field_values(body(d), "displacement")
    assert where == "point" and values == pytest.approx([0, 0, 0, 0.005])


def test_cell_fields_take_the_contract_name_then_the_earlier_one_and_none_when_absent():
    assert field_values(body(von_mises_Pa=np.array([7.0])), "von Mises")[0] == pytest.approx([7.0])
    assert field_values(body(von_mises=np.array([5.0])), "von Mises")[0] == pytest.approx([5.0])
    assert field_values(body(), "contact pressure") == (None, "point")


def test_contact_pressure_is_per_vertex_as_written_and_per_tet_in_earlier_files():
    written = Body(REST, np.zeros((4, 3)), TETS, point_fields={"contact_pressure_Pa": np.array([0.0, 0, 0, 9.0])})
    values, where = field_values(written, "contact pressure")
    assert where == "point" and values == pytest.approx([0, 0, 0, 9.0])
    values, where = field_values(body(contact_pressure_Pa=np.array([4.0])), "contact pressure")
    assert where == "cell" and values == pytest.approx([4.0])


def test_corner_colours_follow_the_vertices_for_point_fields_and_whole_triangles_for_cell_fields():
    d = np.zeros((4, 3))
    d[3, 2] = 1.0                                  # only vertex 3 moves
    b = body(d, region=np.array([1]), von_mises_Pa=np.array([2.0]))
    surface = boundary_of(TETS, 4)
    assert len(surface.faces) == 4
    rgb = corner_colors(b, surface, "displacement", 0.0, 1.0).reshape(-1, 3, 3)
    table = lookup_table("viridis")
    moved = surface.faces == 3
    assert (rgb[moved] == table[-1]).all() and (rgb[~moved] == table[0]).all()
    region = corner_colors(b, surface, "region", 0, 0)
    assert (region == CATEGORY_RGB[1]).all()
    assert (corner_colors(b, surface, "contact pressure", 0, 1) == BODY_RGB).all()   # absent: plain colour


def test_the_boundary_of_two_tets_sharing_a_face_leaves_that_face_out():
    tets = np.array([[0, 1, 2, 3], [1, 2, 3, 4]])
    surface = boundary_of(tets, 5)
    assert len(surface.faces) == 6
    assert not any(set(f) == {1, 2, 3} for f in surface.faces.tolist())
    assert sorted(np.bincount(surface.cells).tolist()) == [3, 3]


def test_legends_name_the_range_with_units_and_the_regions():
    html = legend_html("von Mises", 0.0, 35e3)
    assert "von Mises stress" in html and "0 Pa" in html and "35 kPa" in html
    assert "tip" in legend_html("region", 0, 1, {0: "base", 1: "tip"})
    assert format_value(0.0123, "m") == "12.3 mm" and format_value(2.5e6, "Pa") == "2.5 MPa"


def test_every_camera_preset_sees_the_whole_box_and_looks_at_its_centre():
    from softsim.viewer.cameras import FOV, PRESETS, camera_pose

    lo, hi = np.array([-0.1, 0.0, 0.0]), np.array([0.0, 0.02, 0.015])
    radius = 0.5 * np.linalg.norm(hi - lo)
    for preset in PRESETS:
        position, look_at, up = camera_pose(preset, lo, hi)
        np.testing.assert_allclose(look_at, (lo + hi) / 2)
        distance = np.linalg.norm(position - look_at)
        assert radius / distance <= np.sin(FOV / 2) + 1e-12          # the bounding sphere fits the view
        assert abs(np.dot(up, (look_at - position) / distance)) < 1.0  # up is not the viewing direction
    assert camera_pose("top", lo, hi)[0][2] > hi[2]
    with pytest.raises(ValueError, match="unknown camera preset 'back'"):
        camera_pose("back", lo, hi)
