"""The default inchworm runs on the mesh shipped with softsim and starts from the shipped
warm-start library, whatever mesher is installed and whatever the caches hold."""
import json

import meshio
import numpy as np
import pytest

from softsim.apps.inchworm import shipped
from softsim.apps.inchworm import Inchworm, InchwormParams
from softsim.units import MM


@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(folder))
    return folder


@pytest.fixture(scope="module")
def default_robot():
    return Inchworm()


def test_the_default_robot_runs_on_the_shipped_mesh(default_robot):
    info = json.loads((shipped.DATA_DIR / "inchworm_3000.json").read_text())
    m = meshio.read(shipped.DATA_DIR / "inchworm_3000.vtu")
    mesh = default_robot.mesh
    assert mesh.n_tets == len(m.cells_dict["tetra"]) == info["n_tets"]
    assert np.array_equal(mesh.vertices, m.points) and np.array_equal(mesh.tets, m.cells_dict["tetra"])
    assert shipped.mesh_hash(mesh) == info["sha256"]
    reported = default_robot.mesh_info
    assert reported["source"] == "shipped" and reported["file"] == "inchworm_3000.vtu"
    assert reported["sha256"] == info["sha256"] and reported["n_tets"] == info["n_tets"]
    assert reported["versions"] == info["versions"] and reported["target_tets"] == 3000


def test_a_mesh_passed_in_is_reported_as_the_users():
    from softsim.apps.inchworm import make_inchworm_mesh
    mesh = make_inchworm_mesh(target_tets=600)
    robot = Inchworm(InchwormParams(target_tets=600), mesh=mesh.copy())  # copy: no provenance
    assert robot.mesh_info["source"] == "user" and robot.mesh_info["sha256"] == shipped.mesh_hash(mesh)


def test_the_default_robot_finds_the_shipped_warm_start_library(empty_cache):
    robot = Inchworm()
    path = shipped.shipped_library_path(robot._library_key())
    assert path.is_file(), ("the default robot's warm-start library is not shipped under its key (settings or "
                            "version changed?); rebuild it with `python -m softsim.apps.inchworm.rebuild --regenerate`")
    grid, shapes = robot._pull_library()
    assert robot.library_source == str(path)
    assert shapes.shape == (7, 7) + robot.mesh.vertices.shape
    assert not empty_cache.exists() or not list(empty_cache.rglob("*.npz")), "nothing is built or cached"


@pytest.mark.parametrize("i, j", [(1, 1), (6, 2)])
def test_the_shipped_library_holds_equilibria_of_todays_physics(default_robot, i, j):
    """Each shape is the pulled equilibrium at (grid[i], grid[j]): a solve started from it does not move."""
    robot = default_robot
    grid, shapes = robot._pull_library()
    robot.reset()
    robot.body.positions = shapes[i, j]
    robot.cables[0].set_shortening(grid[i])
    robot.cables[1].set_shortening(grid[j])
    robot.scene.solve_static()
    moved = np.linalg.norm(robot.body.positions - shapes[i, j], axis=1).max()
    assert moved < 1e-3 * MM, (f"the shipped shape ({grid[i] / MM:g}, {grid[j] / MM:g}) mm is {moved / MM:.3g} mm off "
                               f"today's equilibrium; after a physics change rebuild it with "
                               f"`python -m softsim.apps.inchworm.rebuild --regenerate`")
    robot.reset()


def test_a_robot_of_other_settings_builds_and_caches_its_library(empty_cache):
    robot = Inchworm(InchwormParams(target_tets=600, warm_start_grid=2))
    robot._pull_library()
    assert robot.library_source == "built"
    assert len(list((empty_cache / "warm_start").glob("*.npz"))) == 1
    again = Inchworm(InchwormParams(target_tets=600, warm_start_grid=2))
    again._pull_library()
    assert again.library_source == str(robot._library_path())
