"""Camera presets (z is up): where the camera sits and looks for a box of the scene."""
from __future__ import annotations

import numpy as np

#: Preset name -> (direction from the target to the camera, up vector).
PRESETS = {
    "iso": ((1.0, -1.0, 0.8), (0.0, 0.0, 1.0)),
    "top": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "side": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "front": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
}


#: The viewer's vertical field of view, rad.
FOV = float(np.deg2rad(45.0))


def camera_pose(preset: str, lo, hi, fov: float = FOV):
    """``(position, look_at, up)`` that frame the box [lo, hi] (m) from ``preset`` (see
    :data:`PRESETS`) with a vertical field of view ``fov`` (rad)."""
    if preset not in PRESETS:
        raise ValueError(f"unknown camera preset {preset!r}; expected one of {sorted(PRESETS)}")
    direction, up = (np.asarray(v, float) for v in PRESETS[preset])
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre = (lo + hi) / 2
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    distance = 1.1 * radius / np.tan(fov / 2)   # the bounding sphere inside the view cone
    return centre + distance * direction / np.linalg.norm(direction), centre, up
