"""The robot under control, in the planner's units, and the oracle's table of simulated steps.

:class:`RobotPlant` wraps a robot of :mod:`softsim.apps.experiment.robots` (the inchworm, or the
fake robot for fast runs) built from the experiment's ``[robot]`` settings, so the controlled
robot is the one the training data came from. The robot (a :class:`softsim.apps.robot.Robot`)
works in SI units (m, rad); the plant speaks the planner's (mm, deg) through the one mm/deg
adapter, :class:`softsim.apps.robot.MmDegRobot`.

The oracle (:func:`simulate_step_table`) plans with the simulator itself. A quasi-static gait
step of the inchworm ends with the body back in its rest shape at a rigid placement, and nothing
in the scene depends on where the body is (no floor, no gravity by default): the step's motion
in the body's own frame depends on (l1, l2) only. So one simulated step per candidate input, from
the rest pose, gives the exact outcome of that candidate from *any* state -- the same answer as
restoring the scene's saved state (:meth:`get_checkpoint` / :meth:`set_checkpoint`, i.e.
``scene.state()`` / ``set_state()``) and simulating every candidate at every step, at 1/K of its
cost. :func:`invariance_error` measures how exact that is (the inchworm, default mesh: 2e-7 mm
and 3e-7 deg between three start poses, the solver tolerance), and the closed loop reports the
oracle's one-step prediction error on every executed step (2e-7 mm RMS on a 63-step circle).
"""
from __future__ import annotations

import time

import numpy as np

from ..robot import MmDegRobot


class RobotPlant:
    """A robot driven and measured in mm and degrees.

    Parameters
    ----------
    robot_settings : dict
        The ``[robot]`` table (``factory``, ``target_tets``, ``mode``, ``params``), as
        ``make_robot`` takes it.
    make_robot : callable
        ``make_robot(robot_settings) -> Robot``: :func:`softsim.apps.experiment.robots.make_robot`
        (passed in, so that this package never imports the experiment, which runs it as a stage).

    Attributes
    ----------
    robot : softsim.apps.robot.Robot
        The robot itself (SI units).
    steps : int
        Gait steps taken through :meth:`step`.
    """

    def __init__(self, robot_settings: dict, make_robot):
        self.settings = dict(robot_settings)
        self._mm_deg = MmDegRobot(make_robot(self.settings))
        self.robot = self._mm_deg.robot
        self.steps = 0

    def reset(self, state) -> np.ndarray:
        """Put the robot at rest at ``state`` = (y1 mm, y2 mm, theta deg); returns the measured state."""
        y1, y2, theta = (float(v) for v in state)
        return self._mm_deg.reset(y1, y2, theta)

    def state(self) -> np.ndarray:
        """(y1 mm, y2 mm, theta deg)."""
        return self._mm_deg.state()

    def step(self, inputs_mm) -> np.ndarray:
        """One gait step with cable pulls (l1, l2) mm; returns the measured state after it."""
        l1, l2 = (float(v) for v in np.asarray(inputs_mm, dtype=float).reshape(2))
        self._mm_deg.step(l1, l2)
        self.steps += 1
        return self.state()


def simulate_step_table(plant: RobotPlant, candidates, start_state=(0.0, 0.0, 0.0), progress=None):
    """The oracle: every candidate input simulated once from rest at ``start_state``.

    Parameters
    ----------
    plant : RobotPlant
    candidates : ndarray (N, 2)
        Inputs (mm).
    start_state : (3,)
        Pose (mm, mm, deg) every candidate starts from (the robot is reset there each time).
    progress : callable, optional
        ``progress(i, n)`` after each simulated candidate.

    Returns
    -------
    table : learning.planning.RigidStepTable
    info : dict
        ``simulated_steps`` and ``wall_s`` (the oracle's cost).
    """
    from learning.planning import RigidStepTable

    candidates = np.asarray(candidates, dtype=float).reshape(-1, 2)
    t0 = time.perf_counter()
    ends = np.empty((len(candidates), 3))
    for i, u in enumerate(candidates):  # one FEM gait step each: the simulator is the cost here
        plant.reset(start_state)
        ends[i] = plant.step(u)
        if progress is not None:
            progress(i + 1, len(candidates))
    starts = np.repeat(np.asarray(start_state, dtype=float)[None], len(candidates), axis=0)
    table = RigidStepTable.from_steps(candidates, starts, ends)
    return table, {"simulated_steps": int(len(candidates)), "wall_s": time.perf_counter() - t0}


def invariance_error(plant: RobotPlant, inputs_mm, poses) -> dict:
    """How far one step's body-frame motion changes with the start pose (the oracle's premise).

    Simulates ``inputs_mm`` from each of ``poses`` (P, 3) and returns the largest deviation of the
    body-frame increments from the first pose's: ``position_mm`` and ``angle_deg``.
    """
    from learning.planning import body_increments

    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    ends = np.array([plant.step(inputs_mm) if plant.reset(p) is not None else None for p in poses])
    g = body_increments(poses, ends)
    dev = g - g[0]
    return {"position_mm": float(np.abs(dev[:, :2]).max()), "angle_deg": float(np.abs(dev[:, 2]).max())}
