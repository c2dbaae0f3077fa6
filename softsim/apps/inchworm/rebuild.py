"""Rebuild (or check) the inchworm meshes shipped in ``softsim/data/meshes``, the default
robot's warm-start library and the floor robot's (:data:`SHIPPED_FLOOR_LIBRARIES`) with the
installed mesher (see :mod:`softsim.apps.inchworm.shipped`)::

    python -m softsim.apps.inchworm.rebuild --regenerate     # rewrites the files, warns on every difference
    python -m softsim.apps.inchworm.rebuild --check          # compares only; exit status 1 if any differs
    python -m softsim.apps.inchworm.rebuild --floor-libraries  # only the floor robot's libraries
    python -m softsim.apps.inchworm.rebuild --check-libraries  # exit status 1 if one is not found

A shipped library is found by its key, which hashes the code's settings and softsim's version
(:func:`~softsim.apps.inchworm.warm_start.library_key`, :data:`~softsim.apps.inchworm.floor.FLOOR_LIBRARY_RECIPE`):
``--check-libraries`` names every library the current code would not find (then ``--regenerate``
or ``--floor-libraries``).

Its own module because it needs the body generator and the robot, both of which read the shipped
files (:mod:`.shipped` imports neither).
"""
from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

from . import shipped
from .shipped import SHIPPED_TARGETS, ShippedMeshWarning


#: The floor robots whose warm-start libraries ship with softsim: the default mesh, every setting
#: default but these :class:`~softsim.apps.inchworm.floor.FloorParams` (``warm_start=True``).
SHIPPED_FLOOR_LIBRARIES = ({"contact_mode": "fixed-box"}, {"contact_mode": "friction"})
FLOOR_PREFIX = "floor-"


def ship_default_library(directory: Path | None = None) -> Path:
    """Build the default robot's warm-start library from scratch and write it into the package
    (``npz``, compressed) under its cache key, replacing the old one (the floor libraries,
    ``floor-*.npz``, are kept); returns the path."""
    from .robot import Inchworm
    robot = Inchworm()
    grid, shapes = robot._build_library()  # from scratch: neither the package nor the cache
    key = robot._library_key()
    folder = Path(directory) if directory else shipped.WARM_START_DIR
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob("*.npz"):
        if not stale.name.startswith(FLOOR_PREFIX):
            stale.unlink()
    path = folder / f"{key}.npz"
    np.savez_compressed(path, grid=grid, shapes=shapes)
    return path


def floor_robot(settings: dict):
    """The default-mesh floor robot of one :data:`SHIPPED_FLOOR_LIBRARIES` entry."""
    from .floor import FloorInchworm, FloorParams
    return FloorInchworm(floor=FloorParams(warm_start=True, **settings))


def ship_floor_libraries(directory: Path | None = None, out=print) -> list:
    """Build the floor libraries of :data:`SHIPPED_FLOOR_LIBRARIES` from scratch and write them
    into the package (``floor-KEY.npz``, compressed: the grid and the float32 displacements from
    the settled rest shape), replacing the old ones; returns the paths."""
    folder = Path(directory) if directory else shipped.WARM_START_DIR
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob(f"{FLOOR_PREFIX}*.npz"):
        stale.unlink()
    paths = []
    for settings in SHIPPED_FLOOR_LIBRARIES:
        robot = floor_robot(settings)
        grid, shapes = robot._build_floor_library()     # from scratch: neither the package nor the cache
        from .warm_start import quantize
        path = folder / f"{robot._library_key()}.npz"
        np.savez_compressed(path, grid=grid, shapes=quantize(shapes, robot._settled))
        out(f"floor warm-start library {settings}: {path} ({path.stat().st_size / 1e6:.2f} MB)")
        paths.append(path)
    return paths


def missing_libraries(out=print) -> int:
    """How many shipped warm-start libraries (the default robot's and the floor robot's) the
    current code does not find in the package under its key (a setting, the recipe or the version
    changed since they were built: rebuild with ``--regenerate``)."""
    from .robot import Inchworm
    robots = [("default robot", Inchworm())] + [(f"floor robot {s}", floor_robot(s)) for s in SHIPPED_FLOOR_LIBRARIES]
    missing = 0
    for name, robot in robots:
        path = shipped.shipped_library_path(robot._library_key())
        if not path.is_file():
            missing += 1
            out(f"warm-start library of the {name}: MISSING (wanted {path.name}; rebuild with --regenerate)")
        else:
            out(f"warm-start library of the {name}: {path.name} shipped")
    return missing


def regenerate(targets=SHIPPED_TARGETS, write: bool = True, directory: Path | None = None, out=print) -> int:
    """Mesh every shipped size with the installed mesher and compare with the shipped file.

    Parameters
    ----------
    targets : sequence of int
        ``target_tets`` to rebuild (default :data:`SHIPPED_TARGETS`).
    write : bool
        Write the new files (and provenance) into ``directory``; ``False`` only compares.
    directory : Path, optional
        Folder of the shipped meshes (default :data:`softsim.apps.inchworm.shipped.DATA_DIR`).

    Returns
    -------
    int
        Number of meshes that differ from the shipped ones (a :class:`ShippedMeshWarning` is
        issued for each, naming the difference).
    """
    from .body import InchwormBodyParams, generate_inchworm_mesh
    directory = Path(directory or shipped.DATA_DIR)
    params = InchwormBodyParams()
    differ = 0
    for target in targets:
        settings = shipped.inchworm_settings(target)
        mesh = generate_inchworm_mesh(params, settings)
        old = shipped.find_shipped(params, settings, directory)
        if old is None:
            out(f"inchworm_{target}: {mesh.n_tets} tets, {mesh.n_vertices} vertices (not shipped before)")
            differ += 1
        else:
            message = shipped.warn_if_differs(mesh, old, stacklevel=2)
            differ += message is not None
            out(f"inchworm_{target}: {mesh.n_tets} tets, sha256 {shipped.mesh_hash(mesh)[:12]}... "
                + ("equal to the shipped file" if message is None else "DIFFERS: " + message))
        if write:
            info = {**mesh.provenance, "file": f"inchworm_{target}.vtu"}
            shipped.write_shipped(mesh, info, directory)
    return differ


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m softsim.apps.inchworm.rebuild",
                                 description="Rebuild (or check) the inchworm meshes shipped in softsim/data/meshes "
                                             "with the installed mesher.")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--regenerate", action="store_true",
                      help="rewrite every shipped mesh and the default robot's warm-start library")
    mode.add_argument("--check", action="store_true", help="only compare; exit status 1 if any mesh differs")
    mode.add_argument("--check-libraries", action="store_true",
                      help="exit status 1 if the current code does not find a shipped warm-start library")
    mode.add_argument("--floor-libraries", action="store_true",
                      help="only rebuild the floor robot's warm-start libraries")
    ap.add_argument("--targets", type=lambda s: [int(v) for v in s.split(",")], default=list(SHIPPED_TARGETS),
                    help="comma-separated target_tets (default: %(default)s)")
    ap.add_argument("--no-library", action="store_true", help="with --regenerate: keep the warm-start libraries")
    args = ap.parse_args(argv)
    if args.floor_libraries:
        ship_floor_libraries()
        return 0
    if args.check_libraries:
        return 1 if missing_libraries() else 0
    warnings.simplefilter("always", ShippedMeshWarning)
    differ = regenerate(args.targets, write=args.regenerate)
    if args.regenerate and not args.no_library:
        path = ship_default_library()
        print(f"warm-start library of the default robot: {path}")
        ship_floor_libraries()
    print(f"{differ} of {len(args.targets)} meshes differ from the shipped files"
          + (" (rewritten)" if args.regenerate and differ else ""))
    return 1 if (args.check and differ) else 0


if __name__ == "__main__":
    sys.exit(main())
