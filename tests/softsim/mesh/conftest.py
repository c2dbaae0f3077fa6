"""Fixtures of the mesh tests: an isolated mesh cache and the SoftRobots assets shipped in the package."""
import pytest
import trimesh

from softsim.assets import softrobots_asset


@pytest.fixture(autouse=True)
def isolated_cache(tmp_path, monkeypatch):
    """Every test gets its own empty mesh cache (never the user's ~/.cache)."""
    directory = tmp_path / "mesh-cache"
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(directory))
    return directory


@pytest.fixture
def asset():
    """Path of a SoftRobots file shipped in softsim/data/softrobots (never skipped)."""
    return softrobots_asset


@pytest.fixture
def cube_stl(tmp_path):
    """A 20 mm cube surface written as STL (millimetres)."""
    path = tmp_path / "cube.stl"
    trimesh.creation.box((20.0, 20.0, 20.0)).export(path)
    return path
