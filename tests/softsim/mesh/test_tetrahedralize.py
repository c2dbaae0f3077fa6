"""tetrahedralize: closed surface → positive tets with the enclosed volume; bad surfaces → MeshError."""
import importlib
import sys

import numpy as np
import pytest
import trimesh

from softsim.errors import MeshError
from softsim.mesh.tetrahedralize import (RELAXED_MIN_DIHEDRAL_DEG, RELAXED_RADIUS_EDGE, TARGET_TOLERANCE,
                                         check_surface, tetrahedralize)


# The package re-exports the function under the module's name; fetch the module itself.
tetra_module = importlib.import_module("softsim.mesh.tetrahedralize")


def box(size=(20.0, 10.0, 5.0)):
    return trimesh.creation.box(size)


@pytest.mark.parametrize("surface", [box(), trimesh.creation.icosphere(2, radius=10.0),
                                     trimesh.creation.annulus(4.0, 10.0, 6.0)], ids=["box", "sphere", "annulus"])
def test_volume_equals_enclosed_volume_and_tets_are_positive(surface):
    mesh = tetrahedralize(surface, max_volume=5.0, units="mm")
    assert np.all(mesh.volumes() > 0)
    assert mesh.total_volume() * 1e9 == pytest.approx(surface.volume, rel=1e-9)
    lo, hi = mesh.bounding_box()
    np.testing.assert_allclose(np.array([lo, hi]) * 1e3, surface.bounds, atol=1e-9)


def test_units_scale_coordinates_to_metres():
    in_mm = tetrahedralize(box(), units="mm")
    in_m = tetrahedralize(box(), units="m")
    assert in_m.total_volume() == pytest.approx(in_mm.total_volume() * 1e9, rel=1e-9)


def test_max_volume_bounds_the_tets_and_refines():
    coarse = tetrahedralize(box(), max_volume=20.0)
    fine = tetrahedralize(box(), max_volume=2.0)
    assert fine.n_tets > 4 * coarse.n_tets
    # TetGen's final smoothing may enlarge a few tets slightly beyond the bound.
    assert np.quantile(fine.volumes(), 0.95) <= 2.0 and fine.volumes().max() <= 1.5 * 2.0


@pytest.mark.parametrize("target", [1500, 6000])
def test_target_tets_is_reached_within_tolerance(target, recwarn):
    mesh = tetrahedralize(trimesh.creation.icosphere(2, radius=10.0), target_tets=target)
    assert abs(mesh.n_tets / target - 1) <= TARGET_TOLERANCE
    assert not [w for w in recwarn if "not reached" in str(w.message)]


def test_unreachable_target_warns():
    fine_surface = trimesh.creation.icosphere(4, radius=10.0)  # 5120 triangles
    with pytest.warns(UserWarning, match="target_tets=100 not reached"):
        mesh = tetrahedralize(fine_surface, target_tets=100)
    assert mesh.n_tets > 1000


def test_quality_bound_raises_the_minimum_dihedral():
    loose = tetrahedralize(trimesh.creation.icosphere(2, radius=10.0), max_volume=10.0, min_dihedral=0.0,
                           radius_edge=3.0)
    tight = tetrahedralize(trimesh.creation.icosphere(2, radius=10.0), max_volume=10.0, min_dihedral=15.0,
                           radius_edge=1.2)
    assert tight.quality().mean_aspect_ratio < loose.quality().mean_aspect_ratio


def test_inside_out_surface_is_flipped_not_rejected():
    inverted = box()
    inverted.invert()
    assert inverted.volume < 0
    mesh = tetrahedralize(inverted, units="mm")
    assert mesh.total_volume() * 1e9 == pytest.approx(-inverted.volume, rel=1e-9)


def test_accepts_vertex_face_arrays():
    b = box()
    assert tetrahedralize((b.vertices, b.faces)).total_volume() == pytest.approx(b.volume, rel=1e-9)


def open_box():
    b = box()
    return trimesh.Trimesh(b.vertices, b.faces[1:], process=False)


def mis_wound_box():
    b = box()
    faces = b.faces.copy()
    faces[0] = faces[0][::-1]
    return trimesh.Trimesh(b.vertices, faces, process=False)


def overlapping_boxes():
    shifted = box()
    shifted.apply_translation((5.0, 3.0, 2.0))
    return trimesh.util.concatenate([box(), shifted])


def nan_box():
    b = box()
    v = b.vertices.copy()
    v[0, 0] = np.nan
    return trimesh.Trimesh(v, b.faces, process=False)


@pytest.mark.parametrize("surface, message", [
    (open_box(), "not watertight"),
    (mis_wound_box(), "inconsistent winding"),
    (overlapping_boxes(), "self-intersect"),
    (nan_box(), "NaN"),
    (trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), int)), "empty"),
    ((np.zeros((4, 2)), np.zeros((1, 3), int)), r"\(n, 3\)"),
], ids=["open", "winding", "self-intersection", "nan", "empty", "bad-shape"])
def test_bad_surfaces_raise_mesh_error_naming_the_cause(surface, message):
    with pytest.raises(MeshError, match=message):
        tetrahedralize(surface)


def test_check_surface_reports_open_edge_count():
    with pytest.raises(MeshError, match=r"\d+ open boundary edges"):
        check_surface(open_box())


@pytest.mark.parametrize("kwargs, message", [
    (dict(max_volume=1.0, target_tets=10), "not both"),
    (dict(max_volume=-1.0), "max_volume"),
    (dict(target_tets=0), "target_tets"),
    (dict(min_dihedral=40.0), "min_dihedral"),
    (dict(radius_edge=0.5), "radius_edge"),
])
def test_invalid_settings_raise(kwargs, message):
    with pytest.raises(MeshError, match=message):
        tetrahedralize(box(), **kwargs)


def test_failure_is_retried_once_with_relaxed_quality(monkeypatch):
    real = tetra_module._run_tetgen
    calls = []

    def flaky(vertices, faces, max_volume, radius_edge, min_dihedral):
        calls.append((radius_edge, min_dihedral))
        if len(calls) == 1:
            raise RuntimeError("simulated TetGen failure")
        return real(vertices, faces, max_volume, radius_edge, min_dihedral)

    monkeypatch.setattr(tetra_module, "_run_tetgen", flaky)
    mesh = tetrahedralize(box(), min_dihedral=15.0, radius_edge=1.2)
    assert calls == [(1.2, 15.0), (RELAXED_RADIUS_EDGE, RELAXED_MIN_DIHEDRAL_DEG)]
    assert mesh.total_volume() == pytest.approx(box().volume)


def test_failure_after_relaxed_retry_raises_mesh_error(monkeypatch):
    def broken(*args):
        raise RuntimeError("simulated TetGen failure")

    monkeypatch.setattr(tetra_module, "_run_tetgen", broken)
    with pytest.raises(MeshError, match="TetGen.*failed.*relaxed"):
        tetrahedralize(box())


def test_self_intersection_leaves_no_tetgen_files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(MeshError):
        tetrahedralize(overlapping_boxes())
    assert not list(tmp_path.glob("_skipped*"))


def test_unknown_engine_raises():
    with pytest.raises(MeshError, match="unknown tetrahedralisation engine"):
        tetrahedralize(box(), engine="gmsh")


def test_clean_surface_errors_point_to_the_tetwild_engine():
    with pytest.raises(MeshError, match="engine='tetwild'"):
        tetrahedralize(overlapping_boxes())


def test_tetwild_engine_reports_missing_optional_package(monkeypatch):
    monkeypatch.setitem(sys.modules, "pytetwild", None)  # import fails as if not installed
    with pytest.raises(MeshError, match="pytetwild"):
        tetrahedralize(box(), engine="tetwild")


def test_tetwild_engine_meshes_self_intersecting_and_open_surfaces():
    pytest.importorskip("pytetwild", reason="optional engine: pip install pytetwild pyvista")
    union = tetrahedralize(overlapping_boxes(), engine="tetwild", target_tets=1500)
    assert np.all(union.volumes() > 0)
    union_volume = 2 * box().volume - (20 - 5) * (10 - 3) * (5 - 2)
    assert union.total_volume() == pytest.approx(union_volume, rel=0.01)
    closed_by_tetwild = tetrahedralize(open_box(), engine="tetwild")
    assert closed_by_tetwild.total_volume() == pytest.approx(box().volume, rel=0.05)
