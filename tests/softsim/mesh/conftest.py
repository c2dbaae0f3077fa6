"""Fixtures of the mesh tests: an isolated mesh cache and the shared SoftRobots assets."""
from pathlib import Path

import pytest
import trimesh

ASSETS = Path(__file__).resolve().parents[3] / ".." / "shared" / "assets" / "softrobots"


@pytest.fixture(autouse=True)
def isolated_cache(tmp_path, monkeypatch):
    """Every test gets its own empty mesh cache (never the user's ~/.cache)."""
    directory = tmp_path / "mesh-cache"
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(directory))
    return directory


@pytest.fixture
def asset():
    """Path of a file in ../shared/assets/softrobots, or skip the test if it is absent."""
    def get(name):
        path = ASSETS / name
        if not path.is_file():
            pytest.skip(f"shared asset {name} not found at {ASSETS.resolve()} (SoftRobots meshes not checked out)")
        return path
    return get


@pytest.fixture
def cube_stl(tmp_path):
    """A 20 mm cube surface written as STL (millimetres)."""
    path = tmp_path / "cube.stl"
    trimesh.creation.box((20.0, 20.0, 20.0)).export(path)
    return path
