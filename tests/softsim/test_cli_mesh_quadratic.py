"""``softsim mesh --order 2``: quadratic tetra10 output, boundary mid-edge nodes snapped to the
input surface (or to ``--surface`` for a volume input), the snap reported; ``--order 1`` keeps a
quadratic file's corners; ``--surface`` without ``--order 2`` is one clear error."""
import warnings

import meshio
import numpy as np
import pytest
import trimesh

from softsim.cli import main
from softsim.mesh import load_mesh, save_mesh, tetrahedralize, to_quadratic


@pytest.fixture(autouse=True)
def isolated_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(tmp_path / "mesh-cache"))


def test_a_surface_becomes_a_quadratic_mesh_snapped_to_itself(tmp_path, capsys):
    stl = tmp_path / "cube.stl"
    trimesh.creation.box((20.0, 10.0, 10.0)).export(stl)  # mm
    out = tmp_path / "cube.vtu"
    assert main(["mesh", str(stl), "-o", str(out), "--order", "2", "--target-tets", "200"]) == 0
    printed = capsys.readouterr().out
    raw = meshio.read(out)
    assert [b.type for b in raw.cells] == ["tetra10"]
    mesh = load_mesh(out)
    assert mesh.order == 2 and f"{mesh.n_tets} quadratic (10-node) tets" in printed
    assert "mid-edge; quality below is of the corner tets" in printed
    assert "snapped to cube.stl" in printed  # a flat-faced box: every node already on it
    assert mesh.total_volume() == pytest.approx(2e-6, rel=1e-12)


def test_a_volume_mesh_is_snapped_to_the_given_surface(tmp_path, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        linear = tetrahedralize(trimesh.creation.icosphere(1, radius=10.0), target_tets=200, units="mm")
    coarse = save_mesh(linear, tmp_path / "ball.vtu")
    sphere = tmp_path / "sphere.stl"
    trimesh.creation.icosphere(4, radius=10.0).export(sphere)  # mm, like CAD files
    out = tmp_path / "ball2.vtu"
    assert main(["mesh", str(coarse), "-o", str(out), "--order", "2", "--surface", str(sphere)]) == 0
    printed = capsys.readouterr().out
    assert "snapped to sphere.stl" in printed and "largest move 0." in printed
    curved = load_mesh(out)
    exact = 4 / 3 * np.pi * 0.01 ** 3
    assert abs(curved.total_volume() / exact - 1) < 0.01 < abs(linear.total_volume() / exact - 1)
    assert np.allclose(curved.vertices, to_quadratic(linear, sphere).vertices, rtol=0, atol=1e-15)
    straight = tmp_path / "straight.vtu"
    assert main(["mesh", str(coarse), "-o", str(straight), "--order", "2"]) == 0
    assert "straight (no surface to snap to" in capsys.readouterr().out


def test_order_1_keeps_the_corners_of_a_quadratic_file(tmp_path, capsys):
    quadratic = to_quadratic(_cube())
    path = save_mesh(quadratic, tmp_path / "q.vtu")
    out = tmp_path / "lin.vtu"
    assert main(["mesh", str(path), "-o", str(out), "--order", "1"]) == 0
    assert [b.type for b in meshio.read(out).cells] == ["tetra"]
    assert main(["mesh", str(path), "-o", str(tmp_path / "same.vtu")]) == 0  # default: as in the file
    assert [b.type for b in meshio.read(tmp_path / "same.vtu").cells] == ["tetra10"]


def test_surface_without_order_2_is_refused(tmp_path, capsys):
    path = save_mesh(_cube(), tmp_path / "c.vtu")
    assert main(["mesh", str(path), "-o", str(tmp_path / "o.vtu"), "--surface", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "use it with --order 2" in err and not (tmp_path / "o.vtu").exists()
    with pytest.raises(SystemExit) as exit_info:  # argparse: one usage line
        main(["mesh", str(path), "-o", str(tmp_path / "o.vtu"), "--order", "3"])
    assert exit_info.value.code == 2 and "invalid choice: 3" in capsys.readouterr().err


def _cube():
    from softsim.mesh import box_mesh
    return box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
