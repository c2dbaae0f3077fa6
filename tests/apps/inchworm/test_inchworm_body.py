"""The procedural inchworm body: watertight for a sweep of parameters, correct regions, cables
inside material, meshes cleanly at the default resolution."""
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from softsim.errors import MeshError
from softsim.apps.inchworm.body import (FRONT, GRID, REAR, InchwormBodyParams, cable_path_mm, front_box_mm,
                                        inchworm_region_labels, make_inchworm_mesh, make_inchworm_surface,
                                        rear_box_mm)
from softsim.units import MM

pytestmark = pytest.mark.usefixtures("isolated_cache")   # every test: an empty mesh cache of its own

REPO = Path(__file__).resolve().parents[3]
DEFAULT = InchwormBodyParams()


def polygon_area(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def expected_volume(p):
    holes = sum(polygon_area(h) for h in p.hole_polygons_mm())
    return (p.length_mm * p.height_mm - holes) * p.width_mm


SWEEP = [
    DEFAULT,
    InchwormBodyParams(length_mm=100, width_mm=30, height_mm=15, n_cells=5),
    InchwormBodyParams(length_mm=140, width_mm=40, height_mm=25, n_cells=9, web_mm=3.0),
    InchwormBodyParams(front_block_mm=15, rear_block_mm=20, bottom_plate_mm=6, top_skin_mm=2.0),
    InchwormBodyParams(n_cells=1),
    InchwormBodyParams(n_cells=12, web_mm=2.0),
]


@pytest.mark.parametrize("params", SWEEP, ids=lambda p: f"L{p.length_mm:g}-n{p.n_cells}-w{p.web_mm:g}")
def test_surface_is_watertight_with_the_designed_holes(params):
    surface = make_inchworm_surface(params)
    assert surface.is_watertight and surface.is_winding_consistent and surface.volume > 0
    assert surface.volume == pytest.approx(expected_volume(params), rel=1e-9)
    n_holes = len(params.hole_polygons_mm())
    assert n_holes == 3 * params.n_cells - 2
    assert surface.euler_number == 2 - 2 * n_holes  # genus = number of through-holes
    np.testing.assert_allclose(surface.bounds, [[-params.length_mm / 2, -params.width_mm / 2, 0],
                                                [params.length_mm / 2, params.width_mm / 2, params.height_mm]])


def test_holes_stay_inside_the_lattice_band_and_grid():
    p = DEFAULT
    pts = np.vstack(p.hole_polygons_mm())
    assert pts[:, 0].min() > p.rear_end_x_mm and pts[:, 0].max() < p.front_start_x_mm
    assert pts[:, 1].min() >= p.bottom_plate_mm - 1e-12
    assert pts[:, 1].max() <= p.height_mm - p.top_skin_mm + 1e-12


def test_default_dimensions_match_the_brief():
    p = DEFAULT
    assert p.length_mm == pytest.approx(120) and 30 <= p.width_mm <= 40 and 15 <= p.height_mm <= 25
    assert 15 <= p.front_block_mm <= 20 and 15 <= p.rear_block_mm <= 20
    assert min(np.ptp(h, axis=0).min() for h in p.hole_polygons_mm()) >= 3.0  # no sliver holes


@pytest.mark.parametrize("side, sign", [("left", 1), ("right", -1)])
def test_cable_path_runs_rear_to_front_inside_material(side, sign):
    p = DEFAULT
    path = cable_path_mm(p, side)
    assert path[0, 0] < p.rear_end_x_mm and path[-1, 0] > p.front_start_x_mm  # rear anchor -> front pull
    assert np.all(np.diff(path[:, 0]) > 0) and np.diff(path[:, 0]).max() <= p.cable_spacing_mm + 1e-9
    np.testing.assert_allclose(path[:, 1], sign * (p.width_mm / 2 - p.cable_inset_mm))
    np.testing.assert_allclose(path[:, 2], p.cable_z_mm)
    surface = make_inchworm_surface(p)
    # Dense samples along the whole line, not only the polyline points, lie in material with cover.
    dense = np.column_stack([np.linspace(path[0, 0], path[-1, 0], 400), np.full(400, path[0, 1]),
                             np.full(400, path[0, 2])])
    assert surface.contains(dense).all()
    depth = trimesh.proximity.signed_distance(surface, dense)  # positive inside
    assert depth.min() >= 2.0


def test_region_labels_by_x():
    p = DEFAULT
    x_mm = np.array([-59.0, p.rear_end_x_mm - 0.1, p.rear_end_x_mm + 0.1, 0.0, p.front_start_x_mm + 0.1, 59.0])
    points = np.column_stack([x_mm, np.zeros(6), np.full(6, 10.0)]) * MM
    assert inchworm_region_labels(p, points).tolist() == [REAR, REAR, GRID, GRID, FRONT, FRONT]


def test_foot_boxes_cover_the_bottom_of_each_end_block():
    p = DEFAULT
    (flo, fhi), (rlo, rhi) = front_box_mm(p), rear_box_mm(p)
    assert flo[0] == pytest.approx(p.front_start_x_mm) and fhi[0] >= p.length_mm / 2
    assert rhi[0] == pytest.approx(p.rear_end_x_mm) and rlo[0] <= -p.length_mm / 2
    for lo, hi in ((flo, fhi), (rlo, rhi)):
        assert lo[2] <= 0 < hi[2] <= p.bottom_plate_mm
        assert lo[1] <= -p.width_mm / 2 and hi[1] >= p.width_mm / 2


def test_default_mesh_has_labelled_regions_and_clean_tets():
    p = DEFAULT
    mesh = make_inchworm_mesh(p, target_tets=4000)
    assert 3400 <= mesh.n_tets <= 4600
    assert np.all(mesh.volumes() > 0)
    assert mesh.total_volume() == pytest.approx(expected_volume(p) * MM ** 3, rel=1e-9)
    assert mesh.region_names == {FRONT: "front", GRID: "grid", REAR: "rear"}
    volume = np.bincount(mesh.regions, weights=mesh.volumes()) / MM ** 3
    block = p.front_block_mm * p.width_mm * p.height_mm
    assert volume[FRONT] == pytest.approx(block, rel=0.1) and volume[REAR] == pytest.approx(block, rel=0.1)
    q = mesh.quality()
    assert q.n_inverted == 0 and q.n_degenerate == 0 and q.min_dihedral_deg > 2.0
    # Fixed boxes pick bottom vertices of the end blocks only.
    for box, sign in ((front_box_mm(p), 1), (rear_box_mm(p), -1)):
        picked = mesh.select_box(*(np.asarray(box) * MM))
        assert len(picked) >= 10
        assert np.all(mesh.vertices[picked, 2] <= p.foot_box_height_mm * MM + 1e-12)
        assert np.all(sign * mesh.vertices[picked, 0] >= (p.length_mm / 2 - p.front_block_mm) * MM - 1e-12)


@pytest.mark.parametrize("target", [2000, 20000])
def test_mesh_reaches_the_2k_to_20k_range(target, recwarn):
    mesh = make_inchworm_mesh(target_tets=target, cache=False, shipped=False)  # the installed mesher
    assert abs(mesh.n_tets / target - 1) <= 0.2
    assert mesh.quality().min_dihedral_deg > 2.0
    assert not [w for w in recwarn if "not reached" in str(w.message)]


def test_mesh_is_cached_per_parameters(isolated_cache):
    first = make_inchworm_mesh(target_tets=3500)  # a size that is not shipped
    assert len(list(isolated_cache.glob("*.npz"))) == 1 and first.provenance["source"] == "generated"
    again = make_inchworm_mesh(target_tets=3500)
    assert np.array_equal(first.tets, again.tets) and again.region_names == first.region_names
    assert again.provenance["source"] == "cache" and again.provenance["sha256"] == first.provenance["sha256"]
    make_inchworm_mesh(InchwormBodyParams(n_cells=6), target_tets=3500)
    assert len(list(isolated_cache.glob("*.npz"))) == 2


def test_shipped_sizes_do_not_touch_the_cache(isolated_cache):
    mesh = make_inchworm_mesh(target_tets=2000)
    assert mesh.provenance["source"] == "shipped" and not list(isolated_cache.glob("*.npz"))


@pytest.mark.parametrize("change, message", [
    (dict(front_block_mm=60, rear_block_mm=60), "no room"),
    (dict(bottom_plate_mm=12, top_skin_mm=10), "fill the whole"),
    (dict(web_mm=20), "too thick"),
    (dict(cable_z_mm=9), "inside the bottom plate"),
    (dict(width_mm=-1), "width_mm"),
    (dict(n_cells=0), "n_cells"),
])
def test_invalid_params_raise(change, message):
    with pytest.raises(MeshError, match=message):
        dataclasses.replace(DEFAULT, **change)


def test_committed_stl_matches_the_generator(tmp_path):
    committed = REPO / "meshes" / "inchworm_body.stl"
    subprocess.run([sys.executable, str(REPO / "meshes" / "make_inchworm_body.py"), "--out-dir", str(tmp_path)],
                   check=True, capture_output=True)
    fresh = trimesh.load(tmp_path / "inchworm_body.stl")
    stored = trimesh.load(committed)
    assert stored.is_watertight
    assert stored.volume == pytest.approx(fresh.volume, rel=1e-6)
    info = json.loads((tmp_path / "inchworm_body.json").read_text())
    assert info["params"] == DEFAULT.as_dict()
    assert info["region_map"]["default"] == GRID
    assert json.loads((REPO / "meshes" / "inchworm_body.json").read_text())["params"] == DEFAULT.as_dict()
