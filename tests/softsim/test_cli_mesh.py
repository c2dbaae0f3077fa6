"""``softsim mesh``: writes the mesh, prints counts and quality, exits 0; bad input exits 2 with one line."""
import importlib
import re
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
    assert np.ptp(raw.points[:, 0]) == pytest.approx(0.120)  # metres, as the simulator's own VTU output
    assert "region" in raw.cell_data
    assert "length_unit:m" in raw.field_data and raw.field_data["softsim_metres_per_unit"][0] == 1.0
    assert "coordinates in m" in printed


def test_max_volume_is_in_cubic_millimetres(tmp_path):
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((0.02, 0.02, 0.02)).export(cube)  # metres
    out = tmp_path / "cube.msh"
    assert main(["mesh", str(cube), "-o", str(out), "--units", "m", "--max-volume", "20"]) == 0
    mesh = load_mesh(out)  # the MSH file is tagged with its unit (metres)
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


def box_with_void_stl(path, inner_points_into_solid=False):
    outer, inner = trimesh.creation.box((30, 20, 20)), trimesh.creation.box((10, 8, 6))
    if not inner_points_into_solid:
        inner.invert()  # the conventional orientation: into the cavity
    trimesh.util.concatenate([outer, inner]).export(path)
    return path


def test_cavities_and_bodies_are_printed_and_kept_empty(tmp_path, capsys):
    out = tmp_path / "chamber.vtu"
    assert main(["mesh", str(box_with_void_stl(tmp_path / "chamber.stl")), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "shells: 2 (1 bodies, 1 sealed cavities, kept empty)" in printed
    assert "cavity_0: volume 480 mm^3, wall 376 mm^2 (" in printed and "flipped" not in printed
    assert "volume 11520 mm^3" in printed
    assert load_mesh(out).surface_enclosed_volume("cavity_0") == pytest.approx(480e-9)


def test_a_cavity_wound_the_wrong_way_is_flipped_and_said_so(tmp_path, capsys):
    stl = box_with_void_stl(tmp_path / "chamber.stl", inner_points_into_solid=True)
    assert main(["mesh", str(stl), "-o", str(tmp_path / "chamber.msh")]) == 0
    printed = capsys.readouterr().out
    assert "volume 11520 mm^3" in printed
    assert re.search(r"cavity_0: volume 480 mm\^3, .*its triangles pointed into the solid: flipped", printed)
    assert "kept in .vtu output only" in printed


@pytest.mark.parametrize("out_units, extent", [("m", 0.03), ("mm", 30.0), ("cm", 3.0)])
def test_output_unit_is_tagged_and_read_back_in_metres(tmp_path, capsys, out_units, extent):
    stl = box_with_void_stl(tmp_path / "chamber.stl")
    for suffix in (".vtu", ".msh"):
        out = tmp_path / f"chamber{suffix}"
        args = [] if out_units == "m" else ["--out-units", out_units]
        assert main(["mesh", str(stl), "-o", str(out), *args]) == 0
        raw = meshio.read(out)
        assert np.ptp(raw.points[:, 0]) == pytest.approx(extent)
        assert f"length_unit:{out_units}" in raw.field_data
        back = load_mesh(out)  # no units given: the tag decides
        assert np.ptp(back.vertices[:, 0]) == pytest.approx(0.03)
        assert back.total_volume() == pytest.approx(11520e-9)
    assert f"coordinates in {out_units}, tagged in the file" in capsys.readouterr().out


def test_legacy_vtk_output_says_how_to_read_it_back(tmp_path, capsys):
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((20, 20, 20)).export(cube)
    assert main(["mesh", str(cube), "-o", str(tmp_path / "c.vtk")]) == 0
    assert "not recorded in .vtk files: read it back with --units m" in capsys.readouterr().out
    assert load_mesh(tmp_path / "c.vtk", units="m").total_volume() == pytest.approx(8e-6)


def truncated_binary_stl(path):
    trimesh.creation.box((10, 10, 10)).export(path)  # binary STL
    raw = path.read_bytes()
    path.write_bytes(raw[:len(raw) // 2])


def truncated_ascii_stl(path):
    text = trimesh.exchange.stl.export_stl_ascii(trimesh.creation.box((10, 10, 10)))
    path.write_text(text[:len(text) // 2])


@pytest.mark.parametrize("make, message", [
    (truncated_binary_stl, r"bad\.stl: binary STL header announces 12 triangles \(684 bytes\) but the file has 342 bytes"),
    (truncated_ascii_stl, r"bad\.stl: ASCII STL ends without 'endsolid'"),
    (lambda p: p.write_bytes(b"solid x\n"), r"bad\.stl: ASCII STL ends without 'endsolid'"),
    (lambda p: p.write_bytes(b"\x00" * 40), r"bad\.stl: 40 bytes is too short for an STL"),
], ids=["binary", "ascii", "header-only", "short"])
def test_truncated_stl_is_one_clear_line(tmp_path, capsys, make, message):
    path = tmp_path / "bad.stl"
    make(path)
    assert main(["mesh", str(path), "-o", str(tmp_path / "out.vtu")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "charset_normalizer" not in err
    assert re.search(message, err) and "truncated" in err
    assert not (tmp_path / "out.vtu").exists()


def thin_wedge_stl(path, apex_deg=5.0):
    """A prism whose 5-degree edge no tet can avoid: the 10-degree target cannot be met."""
    a = np.radians(apex_deg)
    triangle = np.array([[0.0, 0.0], [20.0, 0.0], [20 * np.cos(a), 20 * np.sin(a)]])
    trimesh.creation.extrude_triangulation(triangle, np.array([[0, 1, 2]]), 10.0).export(path)
    return path


def test_missed_dihedral_target_is_a_warning_with_the_real_value(tmp_path, capsys):
    # --max-volume above the wedge's volume: TetGen's quality refinement alone, as the mesh was before
    # the default density (which refines the wedge to 50k tets, with slivers below the apex angle)
    assert main(["mesh", str(thin_wedge_stl(tmp_path / "wedge.stl")), "-o", str(tmp_path / "w.vtu"),
                 "--max-volume", "1000"]) == 0
    captured = capsys.readouterr()
    assert re.search(r"softsim mesh: warning: minimum dihedral angle 5\.00 deg is below the requested 10 deg "
                     r"in \d+ of \d+ tets", captured.err)
    assert "dihedral angle: min 5.00 deg" in captured.out


def test_met_dihedral_target_gives_no_warning(tmp_path, capsys):
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((20, 20, 20)).export(cube)
    # coarse on purpose (the default density's 25k tets have slivers below 10 deg, and say so)
    assert main(["mesh", str(cube), "-o", str(tmp_path / "c.vtu"), "--max-volume", "30"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_help_does_not_promise_the_dihedral_bound(capsys):
    with pytest.raises(SystemExit):
        main(["mesh", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "not a guarantee" in text and "default m" in text and "--yes" in text


def test_huge_target_is_refused_with_an_estimate(tmp_path, capsys):
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((20, 20, 20)).export(cube)
    started = __import__("time").perf_counter()
    assert main(["mesh", str(cube), "-o", str(tmp_path / "c.vtu"), "--target-tets", "1000000000"]) == 2
    assert __import__("time").perf_counter() - started < 5.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert re.search(r"estimate: ~1,000,000,000 tets, ~\d+ GB of memory, ~[\d,]+ s on one core: more than "
                     r"5,000,000 tets; pass --yes", err)
    assert not (tmp_path / "c.vtu").exists()


def test_tiny_max_volume_is_refused_too(tmp_path, capsys):
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((20, 20, 20)).export(cube)
    assert main(["mesh", str(cube), "-o", str(tmp_path / "c.vtu"), "--max-volume", "1e-6"]) == 2
    assert "pass --yes" in capsys.readouterr().err


def test_yes_confirms_a_large_job_and_prints_the_estimate(tmp_path, capsys, monkeypatch):
    mesh_command = importlib.import_module("softsim.commands.mesh")
    monkeypatch.setattr(mesh_command, "MAX_TETS_UNCONFIRMED", 500)
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((20, 20, 20)).export(cube)
    assert main(["mesh", str(cube), "-o", str(tmp_path / "c.vtu"), "--target-tets", "2000"]) == 2
    assert main(["mesh", str(cube), "-o", str(tmp_path / "c.vtu"), "--target-tets", "2000", "--yes"]) == 0
    assert "estimate: ~2,000 tets" in capsys.readouterr().out


@pytest.mark.parametrize("option, value", [("--target-tets", "0"), ("--target-tets", "-3"), ("--max-volume", "0"),
                                           ("--max-volume", "nan"), ("--max-volume", "-1")])
def test_non_positive_sizes_are_refused_at_parse_time(tmp_path, capsys, option, value):
    with pytest.raises(SystemExit) as exit_info:
        main(["mesh", "in.stl", "-o", str(tmp_path / "o.vtu"), option, value])
    assert exit_info.value.code == 2 and option in capsys.readouterr().err


@pytest.mark.parametrize("output, message", [("blocker/out.vtu", "is not a writable directory"),
                                             ("out.stl", "cannot write out.stl")])
def test_unwritable_output_is_refused_before_meshing(tmp_path, capsys, monkeypatch, output, message):
    (tmp_path / "blocker").write_text("a file, not a folder")
    tetra = importlib.import_module("softsim.mesh.tetrahedralize")
    monkeypatch.setattr(tetra, "_run_tetgen", lambda *a: pytest.fail("meshed before checking the output"))
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((20, 20, 20)).export(cube)
    assert main(["mesh", str(cube), "-o", str(tmp_path / output)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_library_warnings_are_one_readable_line_each(tmp_path, capsys):
    """Issue 30: they were raw ``UserWarning``s with the library's source path and line."""
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((0.02, 0.02, 0.02)).export(cube)  # metres, read as the default mm: 0.035 mm across
    # a size above the cube's volume: the 24 tets of its surface, as before the default density
    assert main(["mesh", str(cube), "-o", str(tmp_path / "c.vtu"), "--max-volume", "1"]) == 0
    assert main(["mesh", str(tmp_path / "c.vtu"), "-o", str(tmp_path / "d.vtu"), "--target-tets", "100"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert err == ["softsim mesh: warning: mesh is too coarse to be trusted: 6 tets give about 0.79 elements through "
                   "the thinnest wall (0.02 mm); results of such a mesh are far from converged. Ask for at least 2 "
                   "(better 3; leave max_volume/target_tets out for the default density)",
                   f"softsim mesh: warning: cube.stl is 3.46e-05 m across when read as 'mm'; is the unit right? "
                   f"(pass units='mm' or units='m')",
                   "softsim mesh: warning: c.vtu is already a volume mesh; max_volume/target_tets are ignored",
                   f"softsim mesh: warning: c.vtu is 3.46e-05 m across when read as 'm'; is the unit right? "
                   f"(pass units='mm' or units='m')"], err


def test_cli_default_density_names_its_rule_and_coarse_meshes_warn_in_one_line(tmp_path, capsys):
    import trimesh

    from softsim.cli import main

    stl = tmp_path / "bar.stl"
    trimesh.creation.box((80.0, 15.0, 15.0)).export(stl)
    assert main(["mesh", str(stl), "-o", str(tmp_path / "bar.vtu"), "--no-cache"]) == 0
    out = capsys.readouterr()
    assert "element size: default element size 4.138 mm = bounding-box diagonal 82.76 mm / 20" in out.out
    assert "too coarse" not in out.err
    assert main(["mesh", str(stl), "-o", str(tmp_path / "bar.vtu"), "--no-cache", "--target-tets", "3"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert any(line.startswith("softsim mesh: warning: target_tets=3 not reached: got 24 tets") for line in err)
    assert any(line.startswith("softsim mesh: warning: mesh is too coarse to be trusted") for line in err)
    assert not any(".py" in line for line in err)             # no source path of the library


def test_cli_region_size_refines_one_body(tmp_path, capsys):
    import trimesh

    from softsim.cli import main

    a, b = trimesh.creation.box((10.0, 10.0, 10.0)), trimesh.creation.box((10.0, 10.0, 10.0))
    b.apply_translation((20.0, 0.0, 0.0))
    stl = tmp_path / "two.stl"
    trimesh.util.concatenate([a, b]).export(stl)
    out = tmp_path / "two.vtu"
    assert main(["mesh", str(stl), "-o", str(out), "--max-volume", "5", "--region-size", "body_1=1"]) == 0
    printed = capsys.readouterr().out
    assert "element size: from --max-volume 5 mm^3; body_1=1 mm" in printed
    counts = [int(n) for n in re.findall(r"body_\d: (\d+) tets", printed)]
    assert len(counts) == 2 and counts[1] > 10 * counts[0]
    assert main(["mesh", str(stl), "-o", str(out), "--region-size", "body_1"]) == 2
    assert "--region-size 'body_1': expected BODY=MM" in capsys.readouterr().err
