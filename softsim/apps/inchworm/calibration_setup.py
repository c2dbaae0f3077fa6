"""The inchworm's calibration setup: the robot held by its front legs (front box fixed, rear
free, as in the gait's pull phase), both cables pulled by known tensions (a load cell on each
motor), 10 markers on its surface; region groups ``grid`` (1) and ``ends`` (0 and 2).
See :mod:`softsim.calibration.setups`."""
import numpy as np

from ...calibration.setups import CalibrationSetup, surface_markers
from .robot import Inchworm

INCHWORM_MARKER_TARGETS_MM = [(-60, 18, 22), (-60, -18, 22), (-60, 18, 0), (-60, -18, 0), (-60, 0, 11),
                              (60, 18, 22), (60, -18, 22), (60, 0, 0), (0, 18, 22), (-30, -18, 22)]
#: (left, right) cable tensions, N: one side, the other, both, unequal pairs
INCHWORM_TENSIONS_N = [(8.0, 0.0), (0.0, 8.0), (16.0, 0.0), (0.0, 16.0), (10.0, 10.0), (20.0, 6.0), (6.0, 20.0),
                       (20.0, 20.0)]


def inchworm_setup(target_tets=3000, **params) -> CalibrationSetup:
    """The inchworm held by its front legs, cables pulled by tensions (module docstring)."""
    robot = Inchworm(target_tets=target_tets, warm_start=False, **params)

    def reset():
        robot.reset()   # front legs fixed, rear free, cables released

    reset()
    return CalibrationSetup(
        "inchworm", robot.scene, {"left_cable": robot.cables[0], "right_cable": robot.cables[1]},
        surface_markers(robot.mesh, INCHWORM_MARKER_TARGETS_MM), {"grid": (1,), "ends": (0, 2)},
        ["grid.E", "ends.E"], ["left_cable.tension_N", "right_cable.tension_N"], np.array(INCHWORM_TENSIONS_N),
        reset, {"tets": robot.body.n_tets, "vertices": robot.body.n_vertices, "robot": robot})


