"""Inchworm meshes shipped inside the package, so the default robot is the same on every machine.

TetGen's output (through trimesh and manifold3d) changes with the installed versions: the default
3,000-tet body once came out with 3,388 tets on one machine and 3,344 on another, and every gait
value moved by 5-12 %. The bodies that the presets, scenes, regression references, tests and
benchmarks use are therefore stored as files in ``softsim/data/meshes/``:

- ``inchworm_<N>.vtu``: binary VTU (meshio), vertices in metres, cell data ``region``
  (0 front, 1 grid, 2 rear);
- ``inchworm_<N>.json``: its provenance: the generator (:class:`InchwormBodyParams` as a dict),
  the tetrahedralisation settings, the versions of tetgen / trimesh / manifold3d / numpy / meshio
  that made it, a content hash (:func:`content_hash`) and the tet / vertex counts.

:func:`softsim.apps.inchworm.body.make_inchworm_mesh` returns the shipped mesh when the
parameters and settings match one (the hash is verified on every load: a corrupted file is a
:class:`~softsim.errors.MeshError`). Regenerating a shipped size with the installed mesher
(``shipped=False``) warns when the result differs from the shipped file.

Rebuild every shipped mesh (and the default robot's warm-start library) with the installed
mesher, or only compare: :mod:`softsim.apps.inchworm.rebuild`::

    python -m softsim.apps.inchworm.rebuild --regenerate     # rewrites the files, warns on every difference
    python -m softsim.apps.inchworm.rebuild --check          # compares only; exit status 1 if any differs
"""
from __future__ import annotations

import functools
import hashlib
import json
import warnings
from pathlib import Path

import numpy as np

from ...errors import MeshError

#: Folder of the shipped meshes (package data).
DATA_DIR = Path(__file__).resolve().parents[2] / "data" / "meshes"  # softsim/data/meshes
#: Folder of the shipped warm-start libraries (package data, next to the meshes).
WARM_START_DIR = DATA_DIR / "warm_start"
#: ``target_tets`` of the shipped default-body meshes: 3,000 is the robot's default (presets,
#: scenes, regression references); 600 the collection tests, 2,000 the robot tests, 4,000
#: :func:`make_inchworm_mesh`'s default, 6,000 / 20,000 the gait benchmark's references.
SHIPPED_TARGETS = (600, 2000, 3000, 4000, 6000, 20000)
#: Packages whose versions decide the mesh; recorded in the provenance.
MESHER_PACKAGES = ("tetgen", "trimesh", "manifold3d", "numpy", "meshio")
FORMAT = "softsim-shipped-mesh/1"


class ShippedMeshWarning(UserWarning):
    """A regenerated mesh differs from the shipped one of the same parameters and settings."""


def mesher_versions() -> dict:
    """Installed versions of :data:`MESHER_PACKAGES` (``"unknown"`` where metadata is missing)."""
    from importlib.metadata import PackageNotFoundError, version
    out = {}
    for name in MESHER_PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:  # pragma: no cover - every one is a dependency
            out[name] = "unknown"
    return out


def content_hash(vertices, tets, regions) -> str:
    """Hex SHA-256 of the mesh content: vertices as little-endian float64 (m), then tets as
    little-endian int64, then regions as little-endian int32, each C-contiguous."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(tets, dtype="<i8").tobytes())
    h.update(np.ascontiguousarray(regions, dtype="<i4").tobytes())
    return h.hexdigest()


def mesh_hash(mesh) -> str:
    """:func:`content_hash` of a :class:`~softsim.mesh.TetMesh`."""
    return content_hash(mesh.vertices, mesh.tets, mesh.regions)


def inchworm_settings(target_tets, max_volume_mm3=None, min_dihedral=None, radius_edge=None,
                      symmetric=True) -> dict:
    """The tetrahedralisation settings of :func:`make_inchworm_mesh`, normalised as they are
    matched against the shipped files (``radius_edge=None`` is "automatic": the default bound,
    or :data:`~softsim.apps.inchworm.body.COARSE_RADIUS_EDGE` if the default cannot get as coarse
    as ``target_tets``)."""
    from ...mesh.tetrahedralize import DEFAULT_MIN_DIHEDRAL_DEG
    if max_volume_mm3 is not None:
        target_tets = None
    return {"target_tets": None if target_tets is None else int(target_tets),
            "max_volume_mm3": None if max_volume_mm3 is None else float(max_volume_mm3),
            "min_dihedral_deg": DEFAULT_MIN_DIHEDRAL_DEG if min_dihedral is None else float(min_dihedral),
            "radius_edge": None if radius_edge is None else float(radius_edge),
            "symmetric": bool(symmetric)}


def _params_dict(params) -> dict:
    # JSON round trip, so that the comparison with a stored entry is exact (floats stay floats)
    return json.loads(json.dumps(params.as_dict()))


@functools.lru_cache(maxsize=None)
def _entries(directory: str) -> tuple:
    """(json path, provenance) of every shipped mesh in ``directory``."""
    out = []
    for path in sorted(Path(directory).glob("inchworm_*.json")):
        try:
            info = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise MeshError(f"shipped mesh provenance {path} is unreadable ({exc}); reinstall softsim or run "
                            f"`python -m softsim.apps.inchworm.rebuild --regenerate`") from None
        if info.get("format") == FORMAT:
            out.append((path, info))
    return tuple(out)


def find_shipped(params, settings: dict, directory: Path | None = None) -> dict | None:
    """Provenance of the shipped mesh made with ``params`` and ``settings`` (see
    :func:`inchworm_settings`), or ``None`` if none is shipped."""
    wanted = _params_dict(params)
    for _, info in _entries(str(directory or DATA_DIR)):
        if info["generator"]["params"] == wanted and info["settings"] == settings:
            return info
    return None


def load_shipped(info: dict, directory: Path | None = None):
    """The shipped mesh of provenance ``info`` as a :class:`~softsim.mesh.TetMesh`, with its
    content hash verified; the mesh carries ``mesh.provenance`` (``info`` plus ``"source":
    "shipped"``).

    Raises
    ------
    MeshError
        If the file is missing, unreadable, or its content differs from the recorded hash.
    """
    from meshio import vtu  # the reader itself: meshio.read() exits the process on a bad file

    from ...mesh.tetmesh import TetMesh
    path = Path(directory or DATA_DIR) / info["file"]
    fix = "reinstall softsim, or rebuild the shipped meshes with `python -m softsim.apps.inchworm.rebuild --regenerate`"
    try:
        m = vtu.read(str(path))
        tets = np.concatenate([c.data for c in m.cells if c.type == "tetra"])
        regions = np.concatenate([np.asarray(r) for r, c in zip(m.cell_data["region"], m.cells) if c.type == "tetra"])
    except Exception as exc:
        raise MeshError(f"shipped mesh {path} is missing or unreadable ({type(exc).__name__}: {exc}); {fix}") from None
    digest = content_hash(m.points, tets, regions)
    if digest != info["sha256"]:
        raise MeshError(f"shipped mesh {path} is corrupted: content sha256 {digest[:12]}... differs from the "
                        f"recorded {info['sha256'][:12]}...; {fix}")
    names = {int(k): v for k, v in info["region_names"].items()}
    mesh = TetMesh(m.points, tets, regions, names)
    mesh.provenance = {**json.loads(json.dumps(info)), "source": "shipped"}  # a copy: the index stays intact
    return mesh


def provenance(mesh, params, settings: dict, file: str | None = None, source: str = "generated",
               radius_edge_used: float | None = None) -> dict:
    """Provenance record of ``mesh`` made by the inchworm generator with the installed mesher."""
    return {
        "format": FORMAT,
        "file": file,
        "source": source,
        "generator": {"function": "softsim.apps.inchworm.body.make_inchworm_mesh", "params": _params_dict(params)},
        "settings": settings,
        "radius_edge_used": radius_edge_used,
        "versions": mesher_versions(),
        "units": "m",
        "n_tets": int(mesh.n_tets),
        "n_vertices": int(mesh.n_vertices),
        "region_names": {str(k): v for k, v in sorted(mesh.region_names.items())},
        "sha256": mesh_hash(mesh),
    }


def difference(mesh, info: dict) -> str | None:
    """``None`` if ``mesh`` equals the shipped mesh of ``info``, else a one-line description
    (tet / vertex counts, hashes, the mesher versions of both)."""
    digest = mesh_hash(mesh)
    if digest == info["sha256"]:
        return None
    mine = getattr(mesh, "provenance", None) or {}
    now = mine.get("versions") or mesher_versions()
    then = info.get("versions", {})
    vers = ", ".join(f"{k} {then.get(k, '?')} -> {now.get(k, '?')}" if then.get(k) != now.get(k) else f"{k} {now.get(k)}"
                     for k in MESHER_PACKAGES)
    return (f"the regenerated inchworm mesh (target_tets={info['settings']['target_tets']}) differs from the shipped "
            f"{info['file']}: {mesh.n_tets} tets / {mesh.n_vertices} vertices vs {info['n_tets']} / "
            f"{info['n_vertices']}, sha256 {digest[:12]}... vs {info['sha256'][:12]}...; mesher versions "
            f"(shipped -> installed): {vers}. Results on this mesh differ from the shipped robot's")


def warn_if_differs(mesh, info: dict, stacklevel: int = 3) -> str | None:
    """Warn (:class:`ShippedMeshWarning`) if ``mesh`` differs from the shipped one; returns the message."""
    message = difference(mesh, info)
    if message is not None:
        warnings.warn(message, ShippedMeshWarning, stacklevel=stacklevel)
    return message


def write_shipped(mesh, info: dict, directory: Path | None = None) -> Path:
    """Write ``mesh`` as ``info["file"]`` (binary VTU, cell data ``region``) and its provenance
    JSON beside it; returns the VTU path."""
    import meshio
    directory = Path(directory or DATA_DIR)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / info["file"]
    meshio.write(path, meshio.Mesh(mesh.vertices, [("tetra", mesh.tets)], cell_data={"region": [mesh.regions]}),
                 binary=True, compression="zlib")
    record = {k: v for k, v in info.items() if k != "source"}
    path.with_suffix(".json").write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    _entries.cache_clear()
    return path


# ---------------------------------------------------------------------- the warm-start library
def shipped_library_path(key: str) -> Path:
    """Path of the shipped warm-start library with cache key ``key`` (it may not exist)."""
    return WARM_START_DIR / f"{key}.npz"
