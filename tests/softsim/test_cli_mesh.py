"""``softsim mesh``: writes the mesh, prints counts and quality, exits 0; bad input exits 2 with one line."""
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest
import trimesh

from softsim.cli import main
from softsim.mesh import load_mesh

REPO = Path(__file__).resolve().parents[2]
INCHWORM_STL = REPO / "meshes" / "inchworm_body.stl"


@pytest.fixture(autouse=True)
def isolated_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(tmp_path / "mesh-cache"))


def test_inchworm_stl_to_vtu_with_regions(tmp_path, capsys):
    out = tmp_path / "body.vtu"
    assert main(["mesh", str(INCHWORM_STL), "-o", str(out), "--target-tets", "5000"]) == 0
    printed = capsys.readouterr().out
    mesh = load_mesh(out)
    assert f"{mesh.n_tets} tets" in printed and f"{mesh.n_vertices} vertices" in printed
    assert "dihedral angle" in printed and "inverted: 0" in printed
    assert abs(mesh.n_tets / 5000 - 1) < 0.2
    assert mesh.region_names == {0: "front", 1: "grid", 2: "rear"}  # from meshes/inchworm_body.json
    assert set(mesh.regions.tolist()) == {0, 1, 2} and "1 grid:" in printed
    raw = meshio.read(out)
    assert np.ptp(raw.points[:, 0]) == pytest.approx(120.0)  # written in mm for ParaView
    assert "region" in raw.cell_data


def test_max_volume_is_in_cubic_millimetres(tmp_path):
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((0.02, 0.02, 0.02)).export(cube)  # metres
    out = tmp_path / "cube.msh"
    assert main(["mesh", str(cube), "-o", str(out), "--units", "m", "--max-volume", "20"]) == 0
    mesh = load_mesh(out)
    assert mesh.total_volume() == pytest.approx(8e-6)
    assert np.quantile(mesh.volumes(), 0.95) <= 20e-9 and mesh.n_tets > 8000 / 20


def test_min_dihedral_option_reaches_tetgen(tmp_path, monkeypatch):
    import importlib
    tetra = importlib.import_module("softsim.mesh.tetrahedralize")
    seen = []
    real = tetra._run_tetgen
    monkeypatch.setattr(tetra, "_run_tetgen", lambda v, f, mv, re, md: seen.append((re, md)) or real(v, f, mv, re, md))
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((20, 20, 20)).export(cube)
    assert main(["mesh", str(cube), "-o", str(tmp_path / "c.vtu"), "--min-dihedral", "12", "--radius-edge", "1.8"]) == 0
    assert seen == [(1.8, 12.0)]


def open_surface(path):
    b = trimesh.creation.box((10, 10, 10))
    trimesh.Trimesh(b.vertices, b.faces[1:], process=False).export(path)


@pytest.mark.parametrize("name, make, message", [
    ("missing.stl", None, "not found"),
    ("empty.stl", lambda p: p.write_bytes(b""), "empty"),
    ("part.step", lambda p: p.write_text("ISO-10303-21;"), "unknown mesh format"),
    ("open.stl", open_surface, "not watertight"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, name, make, message):
    path = tmp_path / name
    if make:
        make(path)
    assert main(["mesh", str(path), "-o", str(tmp_path / "out.vtu")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("softsim mesh: error:") and message in err
    assert not (tmp_path / "out.vtu").exists()


def test_console_script_exit_code_without_traceback(tmp_path):
    result = subprocess.run([sys.executable, "-m", "softsim.cli", "mesh", str(tmp_path / "nope.stl"), "-o",
                             str(tmp_path / "o.vtu")], capture_output=True, text=True, cwd=REPO)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and "not found" in result.stderr
