"""Mesh cache: keyed by content + settings, honours SOFTSIM_CACHE_DIR, tolerant of corrupt entries."""
import importlib
from pathlib import Path

import numpy as np
import pytest

from softsim.mesh import box_mesh, load_mesh
from softsim.mesh import cache

io_module = importlib.import_module("softsim.mesh.io")


def test_cache_dir_default_and_override(monkeypatch, tmp_path):
    monkeypatch.delenv("SOFTSIM_CACHE_DIR")
    assert cache.cache_dir() == Path.home() / ".cache" / "softsim" / "meshes"
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(tmp_path / "elsewhere"))
    assert cache.cache_dir() == tmp_path / "elsewhere"


def test_key_depends_on_content_and_settings():
    base = cache.cache_key(b"abc", {"max_volume": 1.0})
    assert base == cache.cache_key(b"abc", {"max_volume": 1.0})
    assert base != cache.cache_key(b"abd", {"max_volume": 1.0})
    assert base != cache.cache_key(b"abc", {"max_volume": 2.0})


def test_store_and_load_round_trip(isolated_cache):
    mesh = box_mesh(divisions=(2, 1, 1))
    mesh.regions = np.arange(mesh.n_tets) % 2
    mesh.region_names = {0: "x", 1: "y"}
    path = cache.store("k", mesh)
    assert path.parent == isolated_cache
    back = cache.load("k")
    assert np.array_equal(back.tets, mesh.tets) and np.array_equal(back.regions, mesh.regions)
    assert back.region_names == mesh.region_names
    assert cache.load("missing") is None


def test_corrupt_entry_is_a_miss(isolated_cache):
    isolated_cache.mkdir(parents=True)
    (isolated_cache / "bad.npz").write_bytes(b"not a zip")
    assert cache.load("bad") is None


def test_second_load_comes_from_the_cache(cube_stl, monkeypatch, isolated_cache):
    first = load_mesh(cube_stl, max_volume=20.0)
    assert len(list(isolated_cache.glob("*.npz"))) == 1

    def must_not_run(*args, **kwargs):
        raise AssertionError("tetrahedralised again despite a cache hit")

    monkeypatch.setattr(io_module, "tetrahedralize", must_not_run)
    second = load_mesh(cube_stl, max_volume=20.0)
    assert np.array_equal(first.tets, second.tets)
    with pytest.raises(AssertionError, match="despite a cache hit"):
        load_mesh(cube_stl, max_volume=10.0)  # other settings: a miss
    with pytest.raises(AssertionError, match="despite a cache hit"):
        load_mesh(cube_stl, max_volume=20.0, cache=False)


def test_changed_file_content_misses(cube_stl, monkeypatch):
    import trimesh
    load_mesh(cube_stl)
    trimesh.creation.box((20.0, 20.0, 30.0)).export(cube_stl)
    assert load_mesh(cube_stl).total_volume() == pytest.approx(20e-3 * 20e-3 * 30e-3)
