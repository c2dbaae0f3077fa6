"""Fixtures of the viewer tests (the helpers are in _viewer_helpers.py)."""
import pytest

from _viewer_helpers import write_run_folder


@pytest.fixture
def run_folder(tmp_path):
    write_run_folder(tmp_path / "run", frames=3)
    return tmp_path / "run"
