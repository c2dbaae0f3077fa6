"""Quadratic meshes in files: tetra10 cells (VTK_QUADRATIC_TETRA, VTK type 24) in VTU/VTK/MSH,
read back as the same quadratic mesh (curved nodes, regions, names, 6-node surfaces), corners only
on request; mixed linear/quadratic files are refused."""
import meshio
import numpy as np
import pytest

from softsim.errors import MeshError
from softsim.mesh import box_mesh, load_mesh, save_mesh, to_quadratic


@pytest.fixture
def curved_mesh():
    """A quadratic box mesh with two regions, a named surface and one boundary mid-edge node moved
    off its edge (a curved tet), so a round trip must keep every node."""
    linear = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    linear.regions = (np.arange(linear.n_tets) % 2).astype(np.int32)
    linear.region_names = {0: "soft", 1: "stiff"}
    linear.surfaces = {"lid": linear.boundary_faces()[:4]}
    mesh = to_quadratic(linear)
    node = mesh.boundary_faces_quadratic()[0, 3]
    mesh.vertices[node] += 1e-4 * np.array([0.3, -0.2, 0.1])
    return mesh


@pytest.mark.parametrize("suffix", [".vtu", ".vtk", ".msh"])
def test_quadratic_round_trip(tmp_path, curved_mesh, suffix):
    path = save_mesh(curved_mesh, tmp_path / f"q{suffix}")
    raw = meshio.read(path)
    assert [b.type for b in raw.cells if b.type.startswith("tetra")] == ["tetra10"]
    back = load_mesh(path, units="m" if suffix == ".vtk" else None)
    assert back.order == 2
    np.testing.assert_allclose(back.vertices, curved_mesh.vertices, rtol=0, atol=1e-15)
    assert np.array_equal(back.tets, curved_mesh.tets) and np.array_equal(back.regions, curved_mesh.regions)
    assert back.total_volume() == pytest.approx(curved_mesh.total_volume(), rel=1e-12)
    if suffix == ".vtu":
        assert back.region_names == curved_mesh.region_names
        assert np.array_equal(back.surfaces["lid"], curved_mesh.surfaces["lid"])
        assert [b.type for b in raw.cells] == ["tetra10", "triangle6"]


def test_the_vtu_cells_are_vtk_quadratic_tetra(tmp_path, curved_mesh):
    """ParaView reads cell type 24 (VTK_QUADRATIC_TETRA) with meshio's tetra10 node order, the
    order TetMesh uses (corners, then edges 01, 12, 02, 03, 13, 23)."""
    from meshio._vtk_common import meshio_to_vtk_type
    assert meshio_to_vtk_type["tetra10"] == 24 and meshio_to_vtk_type["triangle6"] == 22
    path = save_mesh(curved_mesh, tmp_path / "q.vtu")
    assert b'"types"' in path.read_bytes()


def test_corners_only_on_request_and_mixed_files_refused(tmp_path, curved_mesh):
    path = save_mesh(curved_mesh, tmp_path / "q.vtu")
    corners = load_mesh(path, order=1)
    assert corners.order == 1 and np.array_equal(corners.tets, curved_mesh.corner_tets)
    assert corners.n_vertices == len(np.unique(curved_mesh.corner_tets))
    with pytest.raises(MeshError, match="order must be None"):
        load_mesh(path, order=2)
    linear = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    mixed = tmp_path / "mixed.vtu"
    meshio.write(mixed, meshio.Mesh(curved_mesh.vertices, [("tetra", linear.tets), ("tetra10", curved_mesh.tets)]))
    with pytest.raises(MeshError, match="mixes linear .tetra. and quadratic .tetra10."):
        load_mesh(mixed, units="m")
    assert load_mesh(mixed, units="m", order=1).n_tets == 2 * linear.n_tets
