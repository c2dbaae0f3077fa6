"""render_scene: the body with what its scene's components draw (the floor, an obstacle, a
cable), so a picture shows what the scene is about."""
import numpy as np
import pytest

from softsim import Cable, FixedBox, Material, Scene, SoftBody
from softsim.contact import Contact, MeshObstacle, Plane
from softsim.viz import render_scene
from softsim.viz.scene_picture import PART_COLORS, subdivide


def _near(rgb, colour, tolerance=40):
    """Pixels within ``tolerance`` of an RGB colour (0-255) of any shade of it (scaled 0.45-1)."""
    rgb = rgb.astype(float)
    c = np.asarray(colour[:3], float) * 255
    scale = (rgb @ c) / (c @ c)
    return (np.abs(rgb - scale[..., None] * c).max(axis=2) < tolerance) & (scale > 0.4) & (rgb.max(axis=2) < 250)


@pytest.fixture
def scene(slab):
    scene = Scene(SoftBody(slab, Material(1e5, 0.45)))
    scene.add(FixedBox((-1e-3, -1, -1), (1e-3, 1, 1)))
    scene.add(Cable([[0.039, 0.005, 0.0025], [0.001, 0.005, 0.0025]], name="tendon"))
    return scene


def test_the_floor_the_block_and_the_cable_are_drawn(scene, tmp_path, read_frames, assert_not_blank):
    bare = read_frames(render_scene(scene, path=tmp_path / "bare.png", elev=30) and tmp_path / "bare.png")[0]
    scene.add(Contact([Plane((0, 0, -1e-3)), MeshObstacle.box((0.0, 0.015, 0.0), (0.04, 0.025, 0.01), name="block")]))
    full = read_frames(render_scene(scene, path=tmp_path / "full.png", elev=30) and tmp_path / "full.png")[0]
    assert_not_blank(full)
    red = lambda rgb: (rgb[..., 0] > 150) & (rgb[..., 1] < 60) & (rgb[..., 2] < 60)
    assert red(bare).sum() > 30 and red(full).sum() > 30                    # the cable, seen through the body
    block = _near(full, PART_COLORS["obstacles"]).sum() - _near(bare, PART_COLORS["obstacles"]).sum()
    assert block > 500, "the block is not drawn"
    grey = lambda rgb: (np.ptp(rgb.astype(int), axis=2) < 12) & (rgb.max(axis=2) > 90) & (rgb.max(axis=2) < 200)
    assert grey(full).sum() > grey(bare).sum() + 500, "the floor is not drawn"


def test_subdivision_keeps_area_and_orientation():
    tri = np.array([[[0.0, 0, 0], [2, 0, 0], [0, 1, 0]]])
    fine = subdivide(tri, 4)
    normals = np.cross(fine[:, 1] - fine[:, 0], fine[:, 2] - fine[:, 0])
    assert len(fine) == 16 and np.all(normals[:, 2] > 0) and 0.5 * normals[:, 2].sum() == pytest.approx(1.0)
