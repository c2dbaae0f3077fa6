"""Fixtures of the inchworm tests."""
import pytest


@pytest.fixture
def isolated_cache(tmp_path, monkeypatch):
    """An empty mesh cache of the test's own (never the user's ~/.cache); the mesh tests use it
    on every test (``pytestmark``), the robot tests share the session's cache."""
    directory = tmp_path / "mesh-cache"
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(directory))
    return directory
