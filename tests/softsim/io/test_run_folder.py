"""read_run_folder: every .pvd series of a run folder, frame by frame and part by part, with its
times, its kind and the names of regions, cables, cavities and obstacles as string arrays."""
import numpy as np
import pytest

import softsim
from softsim.actuators import Cable
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.contact import Contact, Plane
from softsim.io import VTUSeries
from softsim.io.run_folder import read_run_folder
from softsim.material import Material
from softsim.mesh import TetMesh
from softsim.scene import Scene


def _scene():
    cube = softsim.box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    regions = (cube.vertices[cube.tets].mean(axis=1)[:, 0] > 0.01).astype(int)
    mesh = TetMesh.from_arrays(cube.vertices, cube.tets, regions, {0: "base", 1: "tip"})
    scene = Scene(SoftBody(mesh, {0: Material(1e5, 0.45), 1: Material(2e5, 0.45)}))
    scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, 0.011, 0.011)))
    cable = scene.add(Cable([[0.019, 0.008, 0.005], [0.001, 0.008, 0.005]], name="tendon"))
    scene.add(Contact([Plane((0, 0, -1e-3), name="ground")]))
    return scene, cable


def test_a_static_and_a_dynamic_series_read_back(tmp_path):
    scene, cable = _scene()
    pull = VTUSeries(tmp_path, "pull", kind="static")
    for k in range(3):
        cable.set_shortening(1e-4 * k)
        scene.solve_static()
        pull.write(scene, k / 2)
    shake = VTUSeries(tmp_path, "shake")
    shake.write(scene.body, 0.0)
    shake.write(scene.body, 0.29)
    (tmp_path / "notes.txt").write_text("not a series\n")

    run = read_run_folder(tmp_path)
    assert sorted(run.series) == ["pull", "shake"]
    assert run.times == {"pull": [0.0, 0.5, 1.0], "shake": [0.0, 0.29]}
    assert run.kinds == {"pull": "static", "shake": "dynamic"} and run.kind == "mixed"
    last = run.series["pull"][-1]
    assert list(last) == ["body", "cables", "floor"] and list(run.series["shake"][0]) == ["body"]
    body = last["body"]
    assert np.abs(body.points + body.point_data["displacement_m"] - scene.body.positions).max() <= 1e-12
    assert body.field_data["region_names"].tolist() == ["base", "tip"]
    assert set(np.unique(body.cell_data["region"][0])) == {0, 1}
    assert last["cables"].field_data["cable_names"].tolist() == ["tendon"]
    assert last["cables"].cell_data["tension_N"][0][0] == pytest.approx(cable.tension) and cable.tension > 0
    assert last["floor"].field_data["obstacle_names"].tolist() == ["ground"]


def test_a_folder_without_series_and_bad_indexes(tmp_path):
    assert read_run_folder(tmp_path).series == {} and read_run_folder(tmp_path).kind is None
    with pytest.raises(FileNotFoundError, match="not found"):
        read_run_folder(tmp_path / "missing")
    (tmp_path / "a.pvd").write_text('<VTKFile type="Collection"><Collection>'
                                    '<DataSet timestep="0" part="0" file="a_000000.vtu"/></Collection></VTKFile>')
    with pytest.raises(FileNotFoundError, match="a_000000.vtu"):
        read_run_folder(tmp_path)
    (tmp_path / "a_000000.vtu").write_text("garbage")
    with pytest.raises(ValueError, match="cannot read a_000000.vtu"):
        read_run_folder(tmp_path)
    (tmp_path / "a.pvd").write_text("<notes/>")
    with pytest.raises(ValueError, match="not a ParaView"):
        read_run_folder(tmp_path)


def test_an_interrupted_series_reads_as_the_frames_it_lists(tmp_path):
    body = SoftBody(softsim.box_mesh(divisions=(1, 1, 1)), Material(1e5, 0.3))
    series = VTUSeries(tmp_path, "s")
    series.write(body, 0.0)
    series.write(body, 0.1)
    (tmp_path / "s_000002.vtu").write_bytes((tmp_path / "s_000001.vtu").read_bytes()[:100])  # cut short, unlisted
    run = read_run_folder(tmp_path)
    assert run.times["s"] == [0.0, 0.1] and run.kind == "dynamic"


def test_an_index_is_read_without_its_frames_and_a_frame_on_demand(tmp_path):
    from softsim.io.run_folder import read_index

    scene, cable = _scene()
    pull = VTUSeries(tmp_path, "pull", kind="static")
    for k in range(2):
        cable.set_shortening(1e-4 * k)
        scene.solve_static()
        pull.write(scene, float(k))
    index = read_index(tmp_path / "pull.pvd")
    assert index.name == "pull" and len(index) == 2 and index.times == [0.0, 1.0]
    assert index.kind == "static" and index.declared and list(index.files[1]) == ["body", "cables", "floor"]
    (tmp_path / "pull_000000.vtu").unlink()     # frame 0 is not read until asked for
    frame = index.read_frame(1)
    body = frame["body"]
    assert np.abs(body.points + body.point_data["displacement_m"] - scene.body.positions).max() <= 1e-12
    assert frame["cables"].field_data["cable_names"].tolist() == ["tendon"]
    with pytest.raises(FileNotFoundError, match="pull_000000.vtu"):
        index.read_frame(0)
    (tmp_path / "b.pvd").write_text('<VTKFile type="Collection"><Collection>'
                                    '<DataSet timestep="soon" part="0" file="x.vtu"/></Collection></VTKFile>')
    with pytest.raises(ValueError, match="timestep 'soon' is not a number"):
        read_index(tmp_path / "b.pvd")
