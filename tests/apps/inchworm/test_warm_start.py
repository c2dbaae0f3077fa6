"""The warm-start library's pieces (softsim.apps.inchworm.warm_start): bilinear interpolation,
the cache round trip, and a key that changes with what decides the shapes."""
import dataclasses

import numpy as np
import pytest

from softsim.apps.inchworm import InchwormParams, warm_start
from softsim.mesh import box_mesh


def test_interpolation_is_exact_at_the_nodes_and_bilinear_between():
    grid = np.linspace(0.0, 0.02, 5)                       # m
    shapes = np.random.default_rng(0).normal(size=(5, 5, 7, 3))
    assert np.array_equal(warm_start.interpolate(grid, shapes, grid[2], grid[3]), shapes[2, 3])
    # a bilinear field f = 1 + 2 l1 + 3 l2 + 4 l1 l2 is reproduced anywhere, the top edge included
    f = lambda a, b: 1 + 2 * a + 3 * b + 4 * a * b       # noqa: E731
    linear = np.array([[np.full((7, 3), f(a, b)) for b in grid] for a in grid])
    for l1, l2 in [(0.0031, 0.0177), (0.02, 0.0), (0.02, 0.02)]:
        assert np.allclose(warm_start.interpolate(grid, linear, l1, l2), f(l1, l2), rtol=0, atol=1e-12)


def test_cubic_interpolation_is_exact_at_the_nodes_and_for_cubics():
    grid = np.linspace(0.0, 0.03, 5)                       # m
    shapes = np.random.default_rng(1).normal(size=(5, 5, 7, 3))
    assert np.allclose(warm_start.interpolate_cubic(grid, shapes, grid[1], grid[4]), shapes[1, 4], rtol=0, atol=1e-14)
    f = lambda a, b: 1 + 2 * a + 3 * b ** 3 + 4 * a ** 2 * b + (a * b) ** 3 / 1e-6   # noqa: E731  bicubic
    cubic = np.array([[np.full((7, 3), f(a, b)) for b in grid] for a in grid])
    for l1, l2 in [(0.0031, 0.0177), (0.03, 0.0), (0.03, 0.03), (0.0, 0.0), (0.029, 0.0011)]:
        assert np.allclose(warm_start.interpolate_cubic(grid, cubic, l1, l2), f(l1, l2), rtol=1e-12, atol=1e-12)
    smooth = np.array([[np.full((7, 3), np.sin(40 * a) * np.cos(30 * b)) for b in grid] for a in grid])
    exact = np.sin(40 * 0.0131) * np.cos(30 * 0.0219)
    err_cubic = abs(warm_start.interpolate_cubic(grid, smooth, 0.0131, 0.0219)[0, 0] - exact)
    err_linear = abs(warm_start.interpolate(grid, smooth, 0.0131, 0.0219)[0, 0] - exact)
    assert err_cubic < 0.2 * err_linear


def test_the_floor_library_is_stored_as_float32_displacements():
    origin = np.random.default_rng(2).normal(size=(6, 3)) * 0.05
    shapes = origin + np.random.default_rng(3).normal(size=(2, 2, 3, 6, 3)) * 0.02
    stored = warm_start.quantize(shapes, origin)
    assert stored.dtype == np.float32
    assert np.abs(warm_start.dequantize(stored, origin) - shapes).max() < 1e-8     # m: float32 of 0.02 m
    assert np.array_equal(warm_start.quantize(warm_start.dequantize(stored, origin), origin), stored)


def test_a_stored_library_loads_back_from_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(tmp_path))
    grid, shapes = np.linspace(0, 1e-2, 3), np.arange(3 * 3 * 4 * 3, dtype=float).reshape(3, 3, 4, 3)
    warm_start.store("k" * 64, grid, shapes)
    loaded_grid, loaded_shapes, path = warm_start.load("k" * 64, (4, 3))
    assert path == tmp_path / "warm_start" / f"{'k' * 64}.npz"
    assert np.array_equal(loaded_grid, grid) and np.array_equal(loaded_shapes, shapes)
    assert warm_start.load("k" * 64, (5, 3)) is None       # shapes of another mesh do not count


@pytest.mark.parametrize("change", [{"grid_youngs_modulus": 1.1e6}, {"warm_start_grid": 9}, {"tolerance": 1e-9},
                                    {"material_model": "corotational", "max_shortening_mm": 15.0}])
def test_the_key_changes_with_the_settings_that_decide_the_shapes(change):
    mesh, params = box_mesh((0, 0, 0), (0.01, 0.01, 0.01)), InchwormParams()
    assert warm_start.library_key(mesh, params) == warm_start.library_key(mesh, InchwormParams())
    assert warm_start.library_key(mesh, dataclasses.replace(params, **change)) != warm_start.library_key(mesh, params)


@pytest.mark.parametrize("change", [{"eyelet_radius_mm": 3.0}, {"anchor_radius_mm": 6.0}])
def test_the_key_changes_with_the_eyelets(change, monkeypatch):
    """Another eyelet radius, or another eyelet *model* (softsim.embedding.EYELET_MODEL) with the
    same radii, is other physics: an old cache file must not be found."""
    mesh, params = box_mesh((0, 0, 0), (0.01, 0.01, 0.01)), InchwormParams()
    key = warm_start.library_key(mesh, params)
    assert warm_start.library_key(mesh, dataclasses.replace(params, **change)) != key
    monkeypatch.setattr(warm_start, "EYELET_MODEL", warm_start.EYELET_MODEL + " (changed)")
    assert warm_start.library_key(mesh, params) != key
