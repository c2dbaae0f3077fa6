"""load_mesh / save_mesh: formats, units, round trips, region labels and bad files."""
import json
import warnings

import meshio
import numpy as np
import pytest
import trimesh

from softsim.errors import MeshError
from softsim.mesh import box_mesh, detect_format, load_mesh, save_mesh
from softsim.mesh.io import apply_region_map



def labelled_box():
    mesh = box_mesh((0, 0, 0), (0.04, 0.02, 0.01), (4, 2, 2))
    centroids = mesh.vertices[mesh.tets].mean(axis=1)
    mesh.regions = (centroids[:, 0] > 0.02).astype(np.int32) + 2 * (centroids[:, 2] > 0.005)
    mesh.region_names = {0: "a", 1: "b", 2: "c", 3: "d"}
    return mesh


def test_stl_is_tetrahedralised_in_metres(cube_stl):
    mesh = load_mesh(cube_stl, max_volume=10.0)  # mm^3, STL read as mm
    assert mesh.total_volume() == pytest.approx(20e-3 ** 3, rel=1e-9)
    assert np.all(mesh.volumes() > 0)
    assert np.allclose(np.ptp(mesh.vertices, axis=0), 0.02)
    assert mesh.volumes().max() <= 1.5 * 10.0e-9


def test_units_argument_scales(cube_stl):
    with pytest.warns(UserWarning, match="34.6 m across"):  # 20 m cube: implausible, but honoured
        in_m = load_mesh(cube_stl, units="m")
    assert in_m.total_volume() == pytest.approx(20.0 ** 3, rel=1e-9)


@pytest.mark.parametrize("fmt", ["obj", "ply", "off"])
def test_other_surface_formats(tmp_path, fmt):
    path = tmp_path / f"ball.{fmt}"
    sphere = trimesh.creation.icosphere(2, radius=10.0)
    sphere.export(path)
    mesh = load_mesh(path)
    assert mesh.total_volume() * 1e9 == pytest.approx(sphere.volume, rel=1e-6)


@pytest.mark.parametrize("suffix", [".vtu", ".msh", ".vtk"])
@pytest.mark.parametrize("units", ["mm", "m"])
def test_volume_round_trip_preserves_vertices_tets_and_labels(tmp_path, suffix, units):
    mesh = labelled_box()
    path = save_mesh(mesh, tmp_path / f"box{suffix}", units=units)
    back = load_mesh(path, units=None if suffix in (".vtu", ".msh") else units)  # VTU and MSH carry a unit tag
    np.testing.assert_allclose(back.vertices, mesh.vertices, rtol=0, atol=1e-15)
    assert np.array_equal(back.tets, mesh.tets)
    assert np.array_equal(back.regions, mesh.regions)
    if suffix != ".vtk":  # legacy VTK keeps labels but not their names
        assert back.region_names == mesh.region_names


def test_vtu_records_its_unit_and_region_cell_data(tmp_path):
    path = save_mesh(labelled_box(), tmp_path / "box.vtu", units="mm")
    raw = meshio.read(path)
    assert np.ptp(raw.points[:, 0]) == pytest.approx(40.0)  # written in mm
    assert np.array_equal(raw.cell_data["region"][0], labelled_box().regions)
    assert load_mesh(path).total_volume() == pytest.approx(labelled_box().total_volume())


@pytest.mark.parametrize("suffix", [".vtu", ".msh"])
def test_files_are_written_in_metres_by_default_and_tagged(tmp_path, suffix):
    mesh = labelled_box()
    path = save_mesh(mesh, tmp_path / f"box{suffix}")
    raw = meshio.read(path)
    np.testing.assert_allclose(raw.points, mesh.vertices, rtol=0, atol=0)  # SI, as the simulator's output
    assert "length_unit:m" in raw.field_data
    if suffix == ".vtu":
        assert raw.field_data["softsim_metres_per_unit"][0] == 1.0
        assert b'Name="length_unit:m"' in path.read_bytes()  # plain field data, shown by ParaView
    back = load_mesh(path)
    np.testing.assert_allclose(back.vertices, mesh.vertices, rtol=0, atol=1e-15)
    assert back.region_names == mesh.region_names  # the tag is not mistaken for a region name


def test_unit_name_tag_alone_decides_the_scale(tmp_path):
    from softsim.mesh.io import add_vtu_field_data
    mesh = box_mesh((0, 0, 0), (0.02, 0.01, 0.01))
    path = tmp_path / "cm.vtu"
    meshio.write(path, meshio.Mesh(mesh.vertices * 100, [("tetra", mesh.tets)]))
    add_vtu_field_data(path, {"length_unit:cm": np.array([1], dtype=np.int32)})
    assert load_mesh(path).total_volume() == pytest.approx(mesh.total_volume())
    assert load_mesh(path, units="mm").total_volume() == pytest.approx(mesh.total_volume() * 1e-3)  # explicit wins


def test_unknown_unit_tag_is_an_error(tmp_path):
    from softsim.mesh.io import add_vtu_field_data
    mesh = box_mesh()
    path = tmp_path / "furlong.vtu"
    meshio.write(path, meshio.Mesh(mesh.vertices, [("tetra", mesh.tets)]))
    add_vtu_field_data(path, {"length_unit:furlong": np.array([1], dtype=np.int32)})
    with pytest.raises(MeshError, match="furlong.vtu: unknown length unit tag 'furlong'"):
        load_mesh(path)


def test_untagged_volume_files_keep_the_millimetre_rule(tmp_path):
    mesh = box_mesh((0, 0, 0), (0.02, 0.01, 0.01))
    path = tmp_path / "plain.vtu"
    meshio.write(path, meshio.Mesh(mesh.vertices * 1e3, [("tetra", mesh.tets)]))
    assert load_mesh(path).total_volume() == pytest.approx(mesh.total_volume())


def test_unwritable_output_is_a_mesh_error(tmp_path):
    (tmp_path / "blocker").write_text("a file")
    with pytest.raises(MeshError, match="could not write"):
        save_mesh(box_mesh(), tmp_path / "blocker" / "out.vtu")


def test_surfaces_that_no_tet_uses_are_refused():
    mesh = box_mesh()
    with pytest.raises(MeshError, match="surface 'lid' uses vertices that no tetrahedron uses"):
        type(mesh).from_arrays(np.vstack([mesh.vertices, [[5.0, 5.0, 5.0]]]), mesh.tets, drop_unused=True,
                               surfaces={"lid": [[0, 1, 8]]})


def test_stl_to_tets_to_vtu_round_trip(cube_stl, tmp_path):
    mesh = load_mesh(cube_stl, max_volume=50.0)
    back = load_mesh(save_mesh(mesh, tmp_path / "cube.vtu"))
    np.testing.assert_allclose(back.vertices, mesh.vertices, atol=1e-15)
    assert np.array_equal(back.tets, mesh.tets)


def test_xml_vtu_named_vtk_is_sniffed(tmp_path):
    path = tmp_path / "actually_vtu.vtk"
    save_mesh(labelled_box(), tmp_path / "real.vtu")
    path.write_bytes((tmp_path / "real.vtu").read_bytes())
    assert detect_format(path) == ("volume", "vtu")
    assert load_mesh(path).n_tets == labelled_box().n_tets


def test_mixed_cells_keep_only_tets(tmp_path):
    mesh = box_mesh(divisions=(2, 1, 1))
    cells = [("vertex", np.array([[0], [1]])), ("line", np.array([[0, 1]])),
             ("triangle", mesh.boundary_faces()), ("tetra", mesh.tets)]
    path = tmp_path / "mixed.vtk"
    meshio.write(path, meshio.Mesh(mesh.vertices * 1e3, cells), binary=True)
    back = load_mesh(path)
    assert back.n_tets == mesh.n_tets and np.array_equal(back.tets, mesh.tets)


def test_inverted_tets_in_a_volume_file(tmp_path):
    mesh = box_mesh(divisions=(2, 1, 1))
    tets = mesh.tets.copy()
    tets[:3] = tets[:3][:, [1, 0, 2, 3]]
    path = tmp_path / "inverted.vtu"
    meshio.write(path, meshio.Mesh(mesh.vertices * 1e3, [("tetra", tets)]))
    with pytest.raises(MeshError, match=r"inverted.*fix_orientation=True"):
        load_mesh(path)
    fixed = load_mesh(path, fix_orientation=True)
    assert np.all(fixed.volumes() > 0) and fixed.total_volume() == pytest.approx(mesh.total_volume())


def test_zero_volume_tets_in_a_volume_file(tmp_path):
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1]], float)
    path = tmp_path / "flat.vtu"
    meshio.write(path, meshio.Mesh(points, [("tetra", np.array([[0, 1, 2, 4], [0, 1, 2, 3]]))]))
    with pytest.raises(MeshError, match="flat.vtu.*zero-volume"):
        load_mesh(path, fix_orientation=True)


def test_nan_coordinates_in_a_volume_file(tmp_path):
    mesh = box_mesh()
    points = mesh.vertices.copy()
    points[2, 1] = np.inf
    path = tmp_path / "nan.vtu"
    meshio.write(path, meshio.Mesh(points, [("tetra", mesh.tets)]))
    with pytest.raises(MeshError, match="NaN/inf"):
        load_mesh(path)


def test_volume_file_without_tets(tmp_path):
    path = tmp_path / "surface_only.vtu"
    meshio.write(path, meshio.Mesh(np.eye(3), [("triangle", np.array([[0, 1, 2]]))]))
    with pytest.raises(MeshError, match="no tetrahedra.*triangle"):
        load_mesh(path)


@pytest.mark.parametrize("name, content, message", [
    ("missing.stl", None, "not found"),
    ("empty.stl", b"", "empty"),
    ("body.step", b"ISO-10303-21;", "unknown mesh format"),
    ("garbage.vtk", b"# vtk DataFile Version 2.0\nnonsense\n", "could not read garbage.vtk"),
    ("garbage.stl", b"solid x\nthis is not an stl\n", "garbage.stl"),
])
def test_bad_files_raise_mesh_error(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(MeshError, match=message):
        load_mesh(path)


def test_open_surface_file_is_rejected_naming_the_file(tmp_path):
    b = trimesh.creation.box((10, 10, 10))
    path = tmp_path / "open.stl"
    trimesh.Trimesh(b.vertices, b.faces[2:], process=False).export(path)
    with pytest.raises(MeshError, match="open.stl.*not watertight"):
        load_mesh(path)


def test_implausible_size_warns(tmp_path):
    path = tmp_path / "tiny.stl"
    trimesh.creation.box((0.02, 0.01, 0.01)).export(path)  # a 2 cm part saved in metres
    with pytest.warns(UserWarning, match="is the unit right"):
        load_mesh(path)  # read as mm: 24 micrometres across
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_mesh(path, units="m")


def test_unknown_output_format(tmp_path):
    with pytest.raises(MeshError, match="cannot write"):
        save_mesh(box_mesh(), tmp_path / "out.stl")


def test_region_sidecar_labels_surface_meshes(cube_stl):
    region_map = {"units": "mm", "names": {"0": "left", "1": "right"}, "default": 0,
                  "boxes": [{"label": 1, "lo": [0, -20, -20], "hi": [20, 20, 20]}]}
    cube_stl.with_suffix(".json").write_text(json.dumps({"region_map": region_map}))
    mesh = load_mesh(cube_stl, max_volume=20.0)
    centroids = mesh.vertices[mesh.tets].mean(axis=1)
    assert np.array_equal(mesh.regions, (centroids[:, 0] >= 0).astype(int))
    assert mesh.region_names == {0: "left", 1: "right"}
    assert set(load_mesh(cube_stl, region_map=False).regions) == {0}


def test_malformed_region_map():
    with pytest.raises(MeshError, match="malformed region map"):
        apply_region_map(box_mesh(), {"boxes": [{"lo": [0, 0, 0]}]})


def test_medit_mesh_with_region_refs(tmp_path):
    mesh = box_mesh(divisions=(2, 1, 1))
    refs = np.arange(mesh.n_tets) % 2
    path = tmp_path / "box.mesh"
    meshio.write(path, meshio.Mesh(mesh.vertices * 1e3, [("tetra", mesh.tets)], cell_data={"medit:ref": [refs]}))
    back = load_mesh(path)
    assert np.array_equal(back.regions, refs) and back.total_volume() == pytest.approx(mesh.total_volume())


XDMF_ONE_TET = """<?xml version="1.0"?>
<Xdmf Version="3.0"><Domain><Grid Name="g">
<Topology TopologyType="Tetrahedron" NumberOfElements="1">
<DataItem Dimensions="1 4" Format="XML" NumberType="Int">0 1 2 3</DataItem></Topology>
<Geometry GeometryType="XYZ"><DataItem Dimensions="4 3" Format="XML">0 0 0 10 0 0 0 10 0 0 0 10</DataItem></Geometry>
</Grid></Domain></Xdmf>
"""


def test_xdmf_loads_or_names_the_missing_h5py(tmp_path):
    path = tmp_path / "one.xdmf"
    path.write_text(XDMF_ONE_TET)
    assert detect_format(path) == ("volume", "xdmf")
    try:
        import h5py  # noqa: F401  (meshio's XDMF reader imports it even for XML data)
    except ImportError:
        with pytest.raises(MeshError, match="could not read one.xdmf as XDMF.*h5py"):
            load_mesh(path)
    else:
        assert load_mesh(path).total_volume() == pytest.approx(1000 / 6 * 1e-9)
