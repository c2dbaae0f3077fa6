"""Every component in the output files: a series frame holds one VTU per part (body, cables,
cavities, obstacles, floor), each readable by meshio, listed in the .pvd with its part and name;
the body's rest points plus displacement_m are the deformed body (ParaView's Warp By Vector)."""
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

import softsim
from softsim.actuators import Cable, CavitySurface, PressureCavity
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.contact import Contact, MeshObstacle, Plane
from softsim.io import VTUSeries
from softsim.io.series import clean_time
from softsim.material import Material
from softsim.mesh import TetMesh
from softsim.scene import Scene


def index_entries(path):
    return [(d.get("timestep"), d.get("part"), d.get("name"), d.get("file"))
            for d in ET.parse(path).getroot().iter("DataSet")]


@pytest.fixture(scope="module")
def actuated(tmp_path_factory):
    """A hollow 30 mm cube clamped at x = 0 with a cable, a pressurised cavity, a block beside it
    and a floor under it, written at rest and inflated + pulled (static, load fractions 0, 1)."""
    cube = softsim.box_mesh(hi=(0.03, 0.03, 0.03), divisions=(3, 3, 3))
    keep = np.any(np.abs(cube.vertices[cube.tets].mean(1) - 0.015) > 0.005, axis=1)
    hollow = TetMesh.from_arrays(cube.vertices, cube.tets[keep])
    scene = Scene(SoftBody(hollow, Material(1e5, 0.45)))
    scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, 0.031, 0.031)))
    cavity = scene.add(PressureCavity(CavitySurface.from_box(hollow, (0.0099,) * 3, (0.0201,) * 3), name="void"))
    cable = scene.add(Cable([[0.029, 0.025, 0.025], [0.002, 0.025, 0.025]], name="top"))
    contact = scene.add(Contact([Plane((0, 0, -0.002)), MeshObstacle.box((0, 0.04, 0), (0.03, 0.05, 0.03), name="block")]))
    out = tmp_path_factory.mktemp("run")
    series = VTUSeries(out, "cube", kind="static")
    series.write(scene, 0.0)
    cavity.set_pressure(2e3)
    cable.set_shortening(2e-4)
    assert scene.solve_static().converged
    series.write(scene, 1.0)
    return scene, cavity, cable, contact, series, out


def test_each_frame_lists_one_file_per_part_with_its_name(actuated):
    *_, series, out = actuated
    entries = index_entries(series.index_path)
    assert [(t, p, n) for t, p, n, _ in entries] == [
        (t, str(k), n) for t in ("0.0", "1.0") for k, n in enumerate(["body", "cables", "cavities", "obstacles", "floor"])]
    assert [f for *_, f in entries][:5] == ["cube_000000.vtu", "cube_000000.cables.vtu", "cube_000000.cavities.vtu",
                                           "cube_000000.obstacles.vtu", "cube_000000.floor.vtu"]
    assert '<!-- softsim: kind="static" -->' in series.index_path.read_text()
    for *_, file in entries:                         # each part reads back with meshio, tagged in metres
        assert meshio.read(out / file).field_data["softsim_metres_per_unit"][0] == 1.0


def test_warp_by_vector_semantic_holds(actuated):
    scene, *_, out = actuated
    body = meshio.read(out / "cube_000001.vtu")
    assert np.array_equal(body.points, scene.body.rest_positions)
    assert np.abs(body.points + body.point_data["displacement_m"] - scene.body.positions).max() <= 1e-12
    assert np.abs(body.point_data["displacement_m"]).max() > 1e-5       # it did deform


def test_the_cable_is_its_polyline_with_tension_and_shortening(actuated):
    _, _, cable, _, _, out = actuated
    m = meshio.read(out / "cube_000001.cables.vtu")
    assert np.allclose(m.points, cable.points(), rtol=0, atol=1e-15)
    assert m.cells_dict["line"].tolist() == [[0, 1]]
    assert m.cell_data["tension_N"][0][0] == pytest.approx(cable.tension) and cable.tension > 0
    assert m.cell_data["shortening_m"][0][0] == pytest.approx(2e-4, rel=1e-6)
    assert "cable_name:top" in m.field_data


def test_the_cavity_wall_carries_its_pressure_and_volume(actuated):
    _, cavity, *_, out = actuated
    m = meshio.read(out / "cube_000001.cavities.vtu")
    assert np.all(m.cell_data["pressure_Pa"][0] == 2e3)
    assert m.field_data["volume_m3"][0] == pytest.approx(cavity.volume, rel=1e-12)
    assert m.field_data["volume_growth_m3"][0] == pytest.approx(cavity.volume_growth, rel=1e-9)
    # the written wall encloses the written volume (triangles point into the cavity)
    p = m.points[m.cells_dict["triangle"]] - m.points.mean(axis=0)
    assert -np.einsum("ij,ij->", p[:, 0], np.cross(p[:, 1], p[:, 2])) / 6 == pytest.approx(cavity.volume, rel=1e-9)
    rest = meshio.read(out / "cube_000000.cavities.vtu")
    assert rest.field_data["volume_m3"][0] == pytest.approx(1e-6, rel=1e-9)


def test_obstacles_and_a_floor_square_under_the_body(actuated):
    scene, *_, out = actuated
    block = meshio.read(out / "cube_000001.obstacles.vtu")
    assert len(block.cells_dict["triangle"]) == 12 and np.allclose(block.points.max(axis=0), (0.03, 0.05, 0.03))
    floor = meshio.read(out / "cube_000001.floor.vtu")
    assert np.allclose(floor.points[:, 2], -0.002)
    x = scene.body.positions
    assert np.all(floor.points[:, :2].min(axis=0) < x[:, :2].min(axis=0))    # wider than the body
    assert np.all(floor.points[:, :2].max(axis=0) > x[:, :2].max(axis=0))
    tri = floor.points[floor.cells_dict["triangle"]]
    assert np.all(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, 2] > 0)   # facing the free side


def test_contact_pressure_of_a_block_pressed_on_a_frictionless_floor():
    """A 10 mm cube (ν = 0) pushed 0.1 mm down by its top face on a frictionless floor is in
    uniaxial compression: its bottom carries the pressure E ε of the strain it took (the
    resultant to 1 %, the vertices' mean to 3 %, vertex by vertex to 15 %, the scatter of a vertex-to-plane barrier on a coarse mesh),
    its top and sides none."""
    E = 1e5
    mesh = softsim.box_mesh(hi=(0.01, 0.01, 0.01), divisions=(2, 2, 2))
    scene = Scene(SoftBody(mesh, Material(E, 0.0)))
    top = scene.add(FixedBox((-1, -1, 0.0099), (1, 1, 1)))
    contact = scene.add(Contact([Plane((0, 0, -2e-5))], activation_distance=5e-5))
    top.set_targets(scene.body.rest_positions[top.vertices] - [0, 0, 1e-4])
    assert scene.solve_static().converged
    x = scene.body.positions
    kind, pressure = contact.output_body_fields(x)["contact_pressure_Pa"]
    bottom = np.isclose(mesh.vertices[:, 2], 0.0)
    expected = E * (1 - (x[top.vertices, 2].mean() - x[bottom, 2].mean()) / 0.01)
    assert kind == "point" and expected > 1e3
    assert contact.total_force(x)[2] == pytest.approx(expected * 1e-4, rel=0.01)
    assert np.mean(pressure[bottom]) == pytest.approx(expected, rel=0.03)
    np.testing.assert_allclose(pressure[bottom], expected, rtol=0.15)
    assert np.all(pressure[~bottom] < 1e-6 * expected)


def test_frame_times_are_written_clean():
    assert repr(clean_time(0.2900000000000002)) == "0.29" and clean_time(1 / 3) == float("0.333333333333")


def test_clean_times_of_a_dynamic_series(tmp_path):
    body = SoftBody(softsim.box_mesh(divisions=(1, 1, 1)), Material(1e5, 0.3))
    series = VTUSeries(tmp_path, "drop")
    t = 0.0
    for _ in range(3):
        series.write(body, t)
        t += 0.1 + 1e-17 * 3                         # accumulated floating-point steps
    assert [e[0] for e in index_entries(series.index_path)] == ["0.0", "0.1", "0.2"]
    assert '<!-- softsim: kind="dynamic" -->' in series.index_path.read_text()
    with pytest.raises(ValueError, match="kind"):
        VTUSeries(tmp_path, "x", kind="quasi")


def test_a_rerun_removes_the_earlier_part_files_too(tmp_path, actuated):
    scene, *_ = actuated
    series = VTUSeries(tmp_path, "cube", kind="static")
    for k in range(3):
        series.write(scene, k / 2)
    assert len(list(tmp_path.glob("cube_*.vtu"))) == 15
    series = VTUSeries(tmp_path, "cube", kind="static")
    series.write(scene.body, 0.0)                    # a bare body: the body part only
    assert sorted(p.name for p in tmp_path.glob("cube_*")) == ["cube_000000.vtu"]
