"""Real SoftRobots meshes (shipped in softsim/data/softrobots) load and tetrahedralise."""
import numpy as np
import pytest

from softsim.mesh import detect_format, load_mesh

FINGER_VOLUME_MM3 = 18508.66  # enclosed volume of finger.stl (assets README)
TRUNK_VOLUME_MM3 = 38611.0


def test_finger_stl_tet_volume_equals_enclosed_volume(asset):
    mesh = load_mesh(asset("finger.stl"), max_volume=50.0)
    assert np.all(mesh.volumes() > 0)
    assert mesh.total_volume() * 1e9 == pytest.approx(FINGER_VOLUME_MM3, rel=1e-3)
    assert mesh.n_tets > 389  # refined beyond the coarse SOFA mesh
    lo, hi = mesh.bounding_box()
    np.testing.assert_allclose(lo * 1e3, [-103.366, 0, 0], atol=1e-3)
    np.testing.assert_allclose(hi * 1e3, [0, 15, 15], atol=1e-3)


def test_finger_vtk_keeps_its_389_positive_tets(asset):
    path = asset("finger.vtk")
    assert detect_format(path) == ("volume", "vtk")  # legacy binary, mixed cells
    mesh = load_mesh(path)
    assert mesh.n_tets == 389 and np.all(mesh.volumes() > 0)
    assert mesh.total_volume() * 1e9 == pytest.approx(FINGER_VOLUME_MM3, rel=1e-6)


def test_diamond_vtk_is_xml_vtu_despite_its_name(asset):
    path = asset("diamond.vtk")
    assert detect_format(path) == ("volume", "vtu")
    mesh = load_mesh(path)
    assert mesh.n_tets == 4147 and mesh.n_vertices == 1628 and np.all(mesh.volumes() > 0)


def test_trunk_stl_tetrahedralises(asset):
    mesh = load_mesh(asset("trunk.stl"), target_tets=3000)
    assert np.all(mesh.volumes() > 0)
    assert mesh.total_volume() * 1e9 == pytest.approx(TRUNK_VOLUME_MM3, rel=1e-3)
    assert mesh.quality().n_degenerate == 0
