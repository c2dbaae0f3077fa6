"""The floor robot's warm-start libraries (softsim.apps.inchworm.floor, FloorParams.warm_start):
the default-mesh libraries ship with softsim under the current code's keys and hold today's gait
steps; a built library is stored as it is used, so a built, a cached and a shipped library give
the same guesses."""
import numpy as np
import pytest

from softsim.apps.inchworm import rebuild, shipped, warm_start
from softsim.apps.inchworm.floor import FLOOR_LIBRARY_PHASES, FloorInchworm, FloorParams
from softsim.units import MM

pytestmark = pytest.mark.slow     # default-mesh floor robots (3,344 tets) settled on the floor


@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(folder))
    return folder


@pytest.fixture(scope="module", params=rebuild.SHIPPED_FLOOR_LIBRARIES, ids=lambda s: s["contact_mode"])
def shipped_robot(request):
    return rebuild.floor_robot(request.param)


def test_the_floor_robot_finds_its_shipped_library(shipped_robot, empty_cache):
    robot = shipped_robot
    path = shipped.shipped_library_path(robot._library_key())
    assert path.is_file(), ("the floor robot's warm-start library is not shipped under its key (settings, recipe or "
                            "version changed?); rebuild it with `python -m softsim.apps.inchworm.rebuild "
                            "--floor-libraries`")
    robot._floor_library = None
    grid, stored = robot.floor_library()
    assert robot.library_source == str(path)
    n = robot.floor_params.warm_start_grid
    assert stored.dtype == np.float32 and stored.shape == (n, n, len(FLOOR_LIBRARY_PHASES)) + robot.mesh.vertices.shape
    assert not empty_cache.exists() or not list(empty_cache.rglob("*.npz")), "nothing is built or cached"
    assert path.stat().st_size < 2e6, f"{path.name} is {path.stat().st_size / 1e6:.1f} MB"


def test_the_shipped_floor_library_holds_todays_gait_step(shipped_robot):
    """Grid point (1, 2) solved again from the settled rest shape, as the library was built: every
    phase lands on the shipped shape (to 1e-3 mm; the library's float32 storage is 4 nm)."""
    robot = shipped_robot
    grid, stored = robot.floor_library()
    shapes = warm_start.dequantize(stored, robot._settled)
    saved = robot._save()
    robot.body.positions = robot._settled
    robot.reset()
    info = {"phases": {}, "frames": {}}
    robot._gait(float(grid[1]), float(grid[2]), info, guesses=False)
    robot._load(saved)
    for k, phase in enumerate(FLOOR_LIBRARY_PHASES):
        moved = np.linalg.norm(info["frames"][phase] - shapes[1, 2, k], axis=1).max()
        assert moved < 1e-3 * MM, (f"{phase}: the shipped shape at ({grid[1] / MM:g}, {grid[2] / MM:g}) mm is "
                                   f"{moved / MM:.3g} mm off today's step; after a physics change rebuild it with "
                                   f"`python -m softsim.apps.inchworm.rebuild --floor-libraries`")


def test_a_built_floor_library_is_used_as_it_is_stored(tmp_path, monkeypatch):
    """Built by one robot (a 2 × 2 grid), loaded from the cache by another: the same float32
    displacements, so both give the same guesses and the same step."""
    monkeypatch.setattr(warm_start, "cache_path", lambda key: tmp_path / f"{key}.npz")
    floor = FloorParams(contact_mode="fixed-box", warm_start=True, warm_start_grid=2)
    built = FloorInchworm(floor=floor, target_tets=600)
    first = built.step(10 * MM, 20 * MM)
    assert built.library_source == "built"
    loaded = FloorInchworm(floor=floor, target_tets=600)
    second = loaded.step(10 * MM, 20 * MM)
    assert loaded.library_source == str(tmp_path / f"{built._library_key()}.npz")
    for a, b in zip(built.floor_library(), loaded.floor_library()):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert np.array_equal(first.state, second.state)
