"""A robot experiment's run folder replayed: the robot's rest mesh rigidly placed at each recorded
planar pose (y1, y2 mm, θ deg), its path so far as a polyline, on a floor.

A trajectory is a CSV whose header has ``step``, ``y1_mm``, ``y2_mm`` and ``theta_deg`` (the
format of :mod:`learning.data`, read here with numpy alone: the simulator core imports no
``learning``). Row k is the state at the start of step k.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..units import MM, deg_to_rad
from .frames import Body, Frame, Triangles

STATE_COLUMNS = ("y1_mm", "y2_mm", "theta_deg")
#: The rest mesh drawn when none is named: the smallest inchworm mesh softsim ships.
DEFAULT_ROBOT_MESH = Path(__file__).resolve().parents[1] / "data" / "meshes" / "inchworm_600.vtu"


def is_trajectory(path) -> bool:
    """Whether ``path`` is a CSV whose header has the state columns."""
    try:
        with open(path) as f:
            header = f.readline().strip().split(",")
    except (OSError, UnicodeDecodeError):
        return False
    return all(c in header for c in ("step",) + STATE_COLUMNS)


def trajectories_in(run_dir) -> list[Path]:
    """The trajectory CSVs under ``run_dir`` (recursively, sorted)."""
    return [p for p in sorted(Path(run_dir).rglob("*.csv")) if is_trajectory(p)]


def read_states(path) -> np.ndarray:
    """(K+1, 3) states of a trajectory CSV in SI: (y1 m, y2 m, θ rad)."""
    path = Path(path)
    with open(path) as f:
        header = f.readline().strip().split(",")
    try:
        columns = [header.index(c) for c in STATE_COLUMNS]
        table = np.genfromtxt(path, delimiter=",", skip_header=1, usecols=columns, ndmin=2)
    except ValueError as exc:
        raise ConfigError(f"{path}: not a trajectory CSV ({exc})") from None
    if table.size == 0:
        raise ConfigError(f"{path}: the trajectory has no rows")
    if not np.all(np.isfinite(table)):
        bad = int(np.argwhere(~np.isfinite(table))[0, 0]) + 2
        raise ConfigError(f"{path}, line {bad}: a state value is missing or not finite")
    return np.column_stack([table[:, :2] * MM, deg_to_rad(table[:, 2])])


def sidecar_region_names(mesh_path) -> dict:
    """Region names from a shipped mesh's JSON sidecar (``{"region_names": {"0": "front", ...}}``)."""
    import json

    try:
        names = json.loads(Path(mesh_path).with_suffix(".json").read_text()).get("region_names", {})
        return {int(k): str(v) for k, v in names.items()}
    except (OSError, ValueError, AttributeError):
        return {}


def floor_square(lo, hi, margin: float = 0.05) -> Triangles:
    """The floor z = 0 as a square (two triangles) covering [lo, hi] in x, y plus ``margin`` m."""
    (x0, y0), (x1, y1) = np.asarray(lo)[:2] - margin, np.asarray(hi)[:2] + margin
    side = max(x1 - x0, y1 - y0)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    h = side / 2
    v = np.array([[cx - h, cy - h, 0], [cx + h, cy - h, 0], [cx + h, cy + h, 0], [cx - h, cy + h, 0]], float)
    return Triangles(v, [[0, 1, 2], [0, 2, 3]])


class TrajectoryRun:
    """Frames of one trajectory: the rest mesh placed at each pose (see the module docstring)."""

    kind = "trajectory"

    def __init__(self, csv_path, mesh_path=None):
        from ..mesh import load_mesh

        self.path = Path(csv_path)
        self.name = self.path.stem
        self.states = read_states(self.path)
        mesh = load_mesh(mesh_path) if mesh_path else load_mesh(DEFAULT_ROBOT_MESH, units="m")
        rest = mesh.vertices
        centre = rest.mean(axis=0)
        self._local = rest - [centre[0], centre[1], 0.0]
        self._rest = rest
        self._tets = mesh.corner_tets
        self._regions = mesh.regions
        self._region_names = dict(mesh.region_names) or sidecar_region_names(mesh_path or DEFAULT_ROBOT_MESH)
        self.times = [float(k) for k in range(len(self.states))]
        self.path_points = np.column_stack([self.states[:, :2], np.zeros(len(self.states))])
        lo = np.minimum(self.path_points.min(axis=0) + self._local.min(axis=0), 0)
        hi = self.path_points.max(axis=0) + self._local.max(axis=0)
        self._floor = floor_square(lo, hi, margin=0.02)

    def __len__(self):
        return len(self.states)

    def bounds(self):
        """The box (lo, hi) of the robot over its whole path, m (what the cameras frame)."""
        lo = self.path_points.min(axis=0) + self._local.min(axis=0) - [0.02, 0.02, 0.0]
        hi = self.path_points.max(axis=0) + self._local.max(axis=0) + [0.02, 0.02, 0.0]
        return lo, hi

    def placed(self, k: int) -> np.ndarray:
        """The rest mesh at pose ``k``: rotated by θ about z, its centre at (y1, y2), (n, 3) m."""
        y1, y2, theta = self.states[k]
        c, s = np.cos(theta), np.sin(theta)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return self._local @ R.T + [y1, y2, 0.0]

    def frame(self, k: int) -> Frame:
        body = Body(self._rest, self.placed(k) - self._rest, self._tets, {"region": self._regions},
                    region_names=self._region_names)
        return Frame(self.times[k], {"body": body}, floor=self._floor, path=self.path_points[:k + 1])
