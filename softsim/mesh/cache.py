"""On-disk cache of tetrahedralised meshes, keyed by input content hash + meshing settings.

Default folder ``~/.cache/softsim/meshes``; set ``SOFTSIM_CACHE_DIR`` to use another one. Entries
are ``<sha256>.npz`` files (vertices in metres, tets, regions, region names), written atomically.
A corrupt or unreadable entry counts as a miss.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from .tetmesh import TetMesh

#: Bump when the meshing pipeline changes in a way that changes its output.
CACHE_FORMAT_VERSION = 1


def cache_dir() -> Path:
    """The cache folder: ``$SOFTSIM_CACHE_DIR`` if set, else ``~/.cache/softsim/meshes``."""
    env = os.environ.get("SOFTSIM_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "softsim" / "meshes"


def cache_key(content: bytes, settings: dict) -> str:
    """Hex SHA-256 of the input bytes, the settings (JSON, sorted keys), the TetGen version and
    :data:`CACHE_FORMAT_VERSION`."""
    try:
        from importlib.metadata import version
        tetgen_version = version("tetgen")
    except Exception:  # pragma: no cover - metadata missing
        tetgen_version = "unknown"
    h = hashlib.sha256()
    h.update(content)
    h.update(json.dumps(settings, sort_keys=True, default=str).encode())
    h.update(f"tetgen={tetgen_version};format={CACHE_FORMAT_VERSION}".encode())
    return h.hexdigest()


def entry_path(key: str, directory: Path | None = None) -> Path:
    return Path(directory or cache_dir()) / f"{key}.npz"


def load(key: str, directory: Path | None = None) -> TetMesh | None:
    """The cached mesh for ``key``, or ``None`` on a miss (or an unreadable entry)."""
    path = entry_path(key, directory)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            names = {int(k): v for k, v in json.loads(str(data["region_names"])).items()}
            return TetMesh(data["vertices"], data["tets"], data["regions"], names)
    except Exception:
        return None


def store(key: str, mesh: TetMesh, directory: Path | None = None) -> Path | None:
    """Write ``mesh`` under ``key``; returns the path, or ``None`` if the folder is not writable
    (caching is an optimisation, never a failure)."""
    path = entry_path(key, directory)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        from tiruntime.atomic import atomic_writer  # not softsim.io (io imports mesh)
        with atomic_writer(path, fsync=False) as f:
            np.savez(f, vertices=mesh.vertices, tets=mesh.tets, regions=mesh.regions,
                     region_names=json.dumps({str(k): v for k, v in mesh.region_names.items()}))
        return path
    except OSError:
        return None
