"""The SoftRobots example meshes (finger, trunk, diamond) used by scenes and tests.

They ship with softsim as package data in ``softsim/data/softrobots/`` (LGPL, from
SofaDefrost/SoftRobots; see the README.md and licence text there for provenance). The environment
variable ``SOFTSIM_SOFTROBOTS_ASSETS`` may name another folder, which is searched first.
"""
import os
from pathlib import Path

from .errors import SoftsimError

#: Folder of the SoftRobots files shipped with the package.
PACKAGE_ASSETS = Path(__file__).resolve().parent / "data" / "softrobots"
#: Files shipped in :data:`PACKAGE_ASSETS`.
SOFTROBOTS_FILES = ("finger.vtk", "finger.stl", "finger_cable.json", "trunk.stl", "diamond.vtk")


def softrobots_asset(name: str) -> Path:
    """Path of a SoftRobots asset file, e.g. ``"finger.vtk"``; raises a clear error if absent.

    Looks in ``$SOFTSIM_SOFTROBOTS_ASSETS`` (if set) and then in the package's
    ``softsim/data/softrobots``.
    """
    candidates = []
    if os.environ.get("SOFTSIM_SOFTROBOTS_ASSETS"):
        candidates.append(Path(os.environ["SOFTSIM_SOFTROBOTS_ASSETS"]).expanduser())
    candidates.append(PACKAGE_ASSETS)
    for folder in candidates:
        if (folder / name).is_file():
            return folder / name
    raise SoftsimError(f"SoftRobots asset {name!r} not found (looked in: {', '.join(str(c) for c in candidates)}); "
                       f"shipped files: {', '.join(SOFTROBOTS_FILES)}")
