"""Locating the SoftRobots example meshes (finger, trunk, diamond) used by scenes and tests.

They are not shipped with softsim (LGPL, SofaDefrost/SoftRobots); softsim looks for them in
``$SOFTSIM_SOFTROBOTS_ASSETS``, then in ``shared/assets/softrobots`` beside the source checkout.
"""
import os
from pathlib import Path

from .errors import SoftsimError


def softrobots_asset(name: str) -> Path:
    """Path of a SoftRobots asset file, e.g. ``"finger.vtk"``; raises a clear error if absent."""
    candidates = []
    if os.environ.get("SOFTSIM_SOFTROBOTS_ASSETS"):
        candidates.append(Path(os.environ["SOFTSIM_SOFTROBOTS_ASSETS"]))
    repo = Path(__file__).resolve().parents[1]
    candidates += [repo.parent / "shared" / "assets" / "softrobots", repo / "shared" / "assets" / "softrobots"]
    for folder in candidates:
        if (folder / name).is_file():
            return folder / name
    raise SoftsimError(f"SoftRobots asset {name!r} not found; set SOFTSIM_SOFTROBOTS_ASSETS to the folder "
                       f"holding it (looked in: {', '.join(str(c) for c in candidates)})")
