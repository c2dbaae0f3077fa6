"""The inchworm's warm-start library: pulled shapes on a regular (l1, l2) grid of cable
shortenings, front foot fixed at the rest placement.

A gait step's pull phase starts from the bilinear interpolation (:func:`interpolate`) of the four
surrounding shapes, which leaves Newton a few iterations. The library depends only on the mesh,
the materials and the solver settings, hashed into :func:`library_key`; it is looked up in the
package (the default robot's ships with softsim, :func:`softsim.apps.inchworm.shipped.shipped_library_path`),
then in the disk cache (:func:`cache_path`, ``$SOFTSIM_CACHE_DIR/warm_start/KEY.npz``); only if
both miss does the robot build it (:meth:`softsim.apps.inchworm.Inchworm._build_library`) and
:func:`store` it. Grid and shapes are in metres.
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
    """Write library ``key`` into the disk cache; a read-only cache only costs the start-up time."""
    from tiruntime.atomic import atomic_writer  # mode 0o666 & ~umask, not mkstemp's 0o600
    path = cache_path(key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_writer(path, fsync=False) as f:
            np.savez(f, grid=grid, shapes=shapes)
    except OSError:
        pass


def interpolate(grid, shapes, l1: float, l2: float) -> np.ndarray:
    """Bilinear interpolation of the library at shortenings (l1, l2) m, in the rest placement."""
    h = grid[1] - grid[0]
    i = min(int(l1 // h), len(grid) - 2)
    j = min(int(l2 // h), len(grid) - 2)
    a, b = l1 / h - i, l2 / h - j
    return ((1 - a) * (1 - b) * shapes[i, j] + a * (1 - b) * shapes[i + 1, j]
            + (1 - a) * b * shapes[i, j + 1] + a * b * shapes[i + 1, j + 1])
