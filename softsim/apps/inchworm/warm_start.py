"""The inchworm's warm-start library: pulled shapes on a regular (l1, l2) grid of cable
shortenings, front foot fixed at the rest placement.

A gait step's pull phase starts from the bilinear interpolation (:func:`interpolate`) of the four
surrounding shapes, which leaves Newton a few iterations. The library depends only on the mesh,
the materials and the solver settings, hashed into :func:`library_key`; it is looked up in the
package (the default robot's ships with softsim, :func:`softsim.apps.inchworm.shipped.shipped_library_path`),
then in the disk cache (:func:`cache_path`, ``$SOFTSIM_CACHE_DIR/warm_start/KEY.npz``); only if
both miss does the robot build it (:meth:`softsim.apps.inchworm.Inchworm._build_library`) and
:func:`store` it. Grid and shapes are in metres.

The floor robot (:class:`~softsim.apps.inchworm.floor.FloorInchworm`) keeps a library of its own
the same way (key ``floor-…``; the default robot's ships for both contact modes), stored as float32
displacements (:func:`quantize`) and interpolated cubically (:func:`interpolate_cubic`).
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ... import __version__
from ...embedding import EYELET_MODEL
from ...mesh.cache import cache_dir
from .shipped import shipped_library_path


def library_key(mesh, params) -> str:
    """Hex SHA-256 that identifies a warm-start library: the mesh, the materials and the solver
    settings of ``params`` (an :class:`~softsim.apps.inchworm.InchwormParams`), the softsim version
    and the eyelet model (:data:`softsim.embedding.EYELET_MODEL`: a library solved with other
    eyelets is other physics, so a changed model must miss every old cache file)."""
    p = params
    h = hashlib.sha256()
    for a in (mesh.vertices, mesh.tets, mesh.regions):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr((__version__, p.grid_youngs_modulus, p.end_youngs_modulus, p.poisson_ratio, p.density,
                   p.max_shortening_mm, p.eyelet_radius_mm, p.anchor_radius_mm, p.warm_start_grid, p.tolerance, p.hessian, p.linear_solver,
                   p.body)).encode())
    if p.material_model != "stable_neo_hookean":  # (keeps the shipped default library's key)
        h.update(p.material_model.encode())
    h.update(f"eyelets {EYELET_MODEL}".encode())
    return h.hexdigest()


def cache_path(key: str) -> Path:
    """Cache file of the library ``key``, next to the mesh cache (``$SOFTSIM_CACHE_DIR``)."""
    return cache_dir() / "warm_start" / f"{key}.npz"


def load(key: str, vertices_shape: tuple):
    """``(grid, shapes, path)`` of library ``key`` from the package, else from the disk cache,
    else ``None`` (a file whose shapes are not ``(n, n) + vertices_shape`` does not count)."""
    for path in (shipped_library_path(key), cache_path(key)):
        try:
            with np.load(path, allow_pickle=False) as f:
                grid, shapes = f["grid"], f["shapes"]
            if shapes.shape[2:] == tuple(vertices_shape):
                return grid, shapes, path
        except (OSError, KeyError, ValueError):
            pass
    return None


def store(key: str, grid, shapes) -> None:
    """Write library ``key`` into the disk cache (the arrays as given: float64 positions, or the
    floor library's float32 displacements); a read-only cache only costs the start-up time."""
    from tiruntime.atomic import atomic_writer  # mode 0o666 & ~umask, not mkstemp's 0o600
    path = cache_path(key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_writer(path, fsync=False) as f:
            np.savez(f, grid=grid, shapes=shapes)
    except OSError:
        pass


def quantize(shapes, origin) -> np.ndarray:
    """``shapes`` (…, n, 3) m as float32 displacements from ``origin`` (n, 3) m: how the floor
    library is stored (half the size; a float32 ulp is 4 nm at the largest displacement, 40 mm,
    far below the solver's tolerance, so the guesses are as good)."""
    return (np.asarray(shapes, float) - origin).astype(np.float32)


def dequantize(stored, origin) -> np.ndarray:
    """The positions (…, n, 3) m of :func:`quantize`'s float32 displacements from ``origin``."""
    return origin + np.asarray(stored, np.float64)


def cubic_weights(grid, value: float):
    """``(indices, weights)`` of the cubic Lagrange interpolation at ``value`` through the four grid
    nodes around it (the window shifted inward at the ends; all nodes if fewer than four):
    exact for cubics, so a smooth field's error is O(h⁴) against the bilinear O(h²)."""
    n = len(grid)
    k = min(4, n)
    h = grid[1] - grid[0]
    i = min(max(int(value // h) - 1, 0), n - k)
    nodes = np.arange(i, i + k)
    t = value / h - nodes                       # offsets from each node, in grid steps
    weights = np.ones(k)
    for a in range(k):
        for b in range(k):
            if a != b:
                weights[a] *= t[b] / (nodes[a] - nodes[b])
    return nodes, weights


def interpolate_cubic(grid, shapes, l1: float, l2: float) -> np.ndarray:
    """Tensor-product cubic Lagrange interpolation (:func:`cubic_weights`) of the library at
    shortenings (l1, l2) m, in the rest placement; exact at the nodes."""
    (i, wi), (j, wj) = cubic_weights(grid, l1), cubic_weights(grid, l2)
    w = np.outer(wi, wj)
    return np.tensordot(w, shapes[i[0]:i[-1] + 1, j[0]:j[-1] + 1], axes=([0, 1], [0, 1]))


def interpolate(grid, shapes, l1: float, l2: float) -> np.ndarray:
    """Bilinear interpolation of the library at shortenings (l1, l2) m, in the rest placement."""
    h = grid[1] - grid[0]
    i = min(int(l1 // h), len(grid) - 2)
    j = min(int(l2 // h), len(grid) - 2)
    a, b = l1 / h - i, l2 / h - j
    return ((1 - a) * (1 - b) * shapes[i, j] + a * (1 - b) * shapes[i + 1, j]
            + (1 - a) * b * shapes[i, j + 1] + a * b * shapes[i + 1, j + 1])
