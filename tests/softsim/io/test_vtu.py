"""write_vtu: a VTU of the current state that meshio (and so ParaView) reads back: rest
positions plus ``displacement_m`` (ParaView's Warp By Vector gives the current ones), tets, named
regions, and stresses in Pa that vanish at rest."""
import meshio
import numpy as np
import pytest

import softsim
from softsim.body import SoftBody
from softsim.io import element_stresses, write_vtu
from softsim.material import Material


@pytest.fixture
def stretched_body():
    mesh = softsim.box_mesh((0, 0, 0), (0.02, 0.01, 0.01), (2, 1, 1), region=3)
    body = SoftBody(mesh, Material(1e5, 0.3))
    x = body.positions
    x[:, 0] *= 1.1
    body.positions = x
    return body


def test_vtu_round_trip(tmp_path, stretched_body):
    body = stretched_body
    velocities = np.ones((body.n_vertices, 3))
    path = write_vtu(body, tmp_path / "sub" / "state.vtu", velocities=velocities)
    m = meshio.read(path)
    assert np.array_equal(m.points, body.rest_positions)
    assert np.array_equal(m.cells_dict["tetra"], body.mesh.tets)
    assert np.allclose(m.point_data["displacement_m"], body.positions - body.rest_positions)
    assert np.allclose(m.point_data["velocity_m_per_s"], velocities)
    assert np.all(m.cell_data["region"][0] == 3) and "region_name:region_3" in m.field_data
    assert np.all(m.cell_data["von_mises_Pa"][0] > 0) and np.all(m.cell_data["piola_norm_Pa"][0] > 0)


def test_warp_by_vector_gives_the_deformed_body(tmp_path, stretched_body):
    """ParaView's Warp By Vector (points + displacement_m, scale 1) draws the current positions."""
    body = stretched_body
    x = body.positions
    x += 1e-3 * np.sin(np.arange(x.size).reshape(x.shape))      # an arbitrary deformation
    body.positions = x
    m = meshio.read(write_vtu(body, tmp_path / "state.vtu"))
    assert np.abs(m.points + m.point_data["displacement_m"] - body.positions).max() <= 1e-12


def test_region_names_are_written(tmp_path):
    from softsim.mesh import TetMesh
    cube = softsim.box_mesh(divisions=(2, 1, 1))
    regions = (cube.vertices[cube.tets].mean(axis=1)[:, 0] > 0.5).astype(int)
    mesh = TetMesh.from_arrays(cube.vertices, cube.tets, regions, {0: "soft", 1: "stiff"})
    body = SoftBody(mesh, {0: Material(1e5, 0.3), 1: Material(1e6, 0.3)})
    m = meshio.read(write_vtu(body, tmp_path / "state.vtu"))
    assert m.field_data["region_name:soft"][0] == 0 and m.field_data["region_name:stiff"][0] == 1
    assert softsim.load_mesh(tmp_path / "state.vtu").region_names == {0: "soft", 1: "stiff"}


def test_vtu_is_tagged_as_metres_like_every_softsim_file(tmp_path, stretched_body):
    """The simulator's snapshot and ``softsim mesh`` output carry the same unit tag, so they
    overlay in ParaView, and load_mesh reads a snapshot back in metres without being told."""
    body = stretched_body
    path = write_vtu(body, tmp_path / "state.vtu")
    m = meshio.read(path)
    assert "length_unit:m" in m.field_data and m.field_data["softsim_metres_per_unit"][0] == 1.0
    back = softsim.load_mesh(path)                      # the rest mesh
    np.testing.assert_allclose(back.vertices, body.rest_positions, rtol=0, atol=1e-15)
    assert np.all(back.regions == 3)


def test_uniaxial_stress_values(stretched_body):
    """x stretched by 1.1 with the sides held: Cauchy σ = P Fᵀ / J from the neo-Hookean P."""
    body = stretched_body
    vm, pn = element_stresses(body)
    mat = body.materials[3]
    mu, lp = mat.shear_modulus, mat.lame_lambda + mat.shear_modulus
    alpha = 1 + mu / lp
    J = 1.1
    P = np.diag([mu * 1.1 + lp * (J - alpha), mu + lp * (J - alpha) * 1.1, mu + lp * (J - alpha) * 1.1])
    sigma = P @ np.diag([1.1, 1.0, 1.0]) / J
    expected = abs(sigma[0, 0] - sigma[1, 1])  # von Mises of diag(a, b, b) is |a − b|
    assert np.allclose(vm, expected, rtol=1e-9)
    assert np.allclose(pn, np.linalg.norm(P), rtol=1e-9)


def test_rest_state_is_stress_free_and_non_vtu_is_rejected(tmp_path):
    body = SoftBody(softsim.box_mesh(divisions=(1, 1, 1)), Material(1e5, 0.3, model="corotational"))
    vm, pn = element_stresses(body)
    assert np.abs(vm).max() < 1e-9 and np.abs(pn).max() < 1e-9
    with pytest.raises(ValueError, match=".vtu"):
        write_vtu(body, tmp_path / "state.vtk")


def test_a_quadratic_body_is_written_as_tetra10_and_reads_back(tmp_path):
    """VTK quadratic tetra cells: every node (mid-edge ones included) carries its displacement,
    and load_mesh reads the snapshot back as the quadratic rest mesh."""
    from softsim.mesh import to_quadratic
    body = SoftBody(to_quadratic(softsim.box_mesh((0, 0, 0), (0.02, 0.01, 0.01), (2, 1, 1), region=3)),
                    Material(1e5, 0.3))
    x = body.positions
    x[:, 0] *= 1.1
    body.positions = x
    path = write_vtu(body, tmp_path / "state.vtu")
    m = meshio.read(path)
    assert [b.type for b in m.cells] == ["tetra10"]
    assert np.array_equal(m.cells_dict["tetra10"], body.mesh.tets)
    assert np.abs(m.points + m.point_data["displacement_m"] - body.positions).max() <= 1e-12
    vm, _ = element_stresses(body)  # uniform stretch: every element, every quadrature point alike
    assert np.allclose(m.cell_data["von_mises_Pa"][0], vm) and np.allclose(vm, vm[0], rtol=1e-9) and vm[0] > 0
    back = softsim.load_mesh(path)
    assert back.order == 2 and np.allclose(back.vertices, body.rest_positions, rtol=0, atol=1e-15)


def test_a_quadratic_series_indexes_tetra10_frames(tmp_path):
    from softsim.io import VTUSeries
    from softsim.mesh import to_quadratic
    body = SoftBody(to_quadratic(softsim.box_mesh(divisions=(1, 1, 1))), Material(1e5, 0.3))
    series = VTUSeries(tmp_path, "q")
    for k in range(2):
        series.write(body, time=0.1 * (k + 1), stress=False)
    assert "q_000001.vtu" in series.index_path.read_text()
    assert [b.type for b in meshio.read(tmp_path / "q_000001.vtu").cells] == ["tetra10"]
