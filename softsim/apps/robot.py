"""What the experiment, coverage and control stages need of a robot, and the one mm/deg adapter.

:class:`Robot` is the protocol every robot factory of :mod:`softsim.apps.experiment.robots`
returns (the FEM :class:`~softsim.apps.inchworm.Inchworm`, the
:class:`~softsim.apps.inchworm.floor.FloorInchworm` on a floor and the analytic
:class:`~softsim.apps.experiment.fake_robot.FakeInchworm` implement it; nothing needs to subclass
it). A robot works in SI units (m, rad). The stages speak millimetres and degrees (the CSV files,
the policies, the planner); :class:`MmDegRobot` is the one place where a robot's poses and inputs
cross between the two, through :mod:`softsim.units`.

How to plug in a robot of your own: ``docs/recipes/robot.md``.
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import SoftsimError
from ..units import deg_to_rad, m_to_mm, mm_to_m, rad_to_deg, wrap_degrees

#: The methods of :class:`Robot` (what :func:`missing_methods` looks for).
ROBOT_METHODS = ("reset", "state", "step", "get_checkpoint", "set_checkpoint")


class RobotStateError(SoftsimError, ValueError):
    """A robot returned a state that is not three finite numbers ``(y1 m, y2 m, theta rad)``."""


@runtime_checkable
class Robot(Protocol):
    """A planar robot driven by two inputs per gait step, with a checkpoint that resumes it bit for bit.

    The state is the planar pose ``(y1, y2, theta)``: a position in metres and a heading in
    radians, read the same way at every step (for the inchworm: the mass centre on the floor
    plane and the heading of its rear-to-front axis). The inputs ``(l1, l2)`` are the two cable
    shortenings of one gait step, in metres.

    The experiment's input box (``[experiment]``'s bounds in mm, the planner's candidates) is
    chosen by the stages, not read from the robot; a robot refuses an input it cannot apply with
    :class:`~softsim.errors.ActuationError`.

    Optional: a ``mesh_info`` attribute (a JSON-serialisable dict saying which mesh a FEM robot
    runs on) is copied into every collected trajectory's sidecar.
    """

    def reset(self, y1: float = 0.0, y2: float = 0.0, theta: float = 0.0) -> Any:
        """Put the robot at rest at position ``(y1, y2)`` m with heading ``theta`` rad.

        Afterwards :meth:`state` reads that pose (up to how the robot settles: the floor robot
        settles under its weight) and the next :meth:`step` starts a fresh gait step. The return
        value is ignored.
        """

    def state(self) -> np.ndarray:
        """The pose now: ``array([y1 m, y2 m, theta rad])``, three finite floats.

        ``theta`` may be any real number; the adapter wraps its degrees to (-180, 180].
        """

    def step(self, l1: float, l2: float) -> Any:
        """One gait step with inputs ``l1``, ``l2`` (m), called positionally.

        Returns
        -------
        object
            With ``.state``: the pose after the step, as :meth:`state` returns it, and
            ``.info``: a dict of diagnostics (free form; not written to the data files).

        Raises
        ------
        softsim.errors.SoftsimError
            When the step cannot be done: :class:`~softsim.errors.ActuationError` for an input
            outside what the robot accepts or cannot reach, :class:`~softsim.errors.SolverDivergedError`
            for a simulator failure. The robot should be left as it was before the step. The
            collector records such a failure (``on_failure``); any other exception stops it.
        """

    def get_checkpoint(self) -> dict:
        """Everything the next steps read, as a dict ``str -> numpy array`` of plain values.

        The arrays are saved with :func:`numpy.savez` and loaded back without pickle
        (``allow_pickle=False``), so they hold numbers, booleans or strings, never objects; the
        keys are plain names (the collector prefixes them with ``robot__``). A checkpoint taken
        between steps must be the robot's *whole* state: a robot restored from it and stepped
        with the same inputs gives bit-identical states. (The inchworm's holds its scene's
        :class:`~softsim.state.SimState` and :class:`~softsim.state.Control`; the fake robot's
        its pose and step count.) What is a pure function of the robot's parameters (a mesh, a
        warm-start library) need not be in it.
        """

    def set_checkpoint(self, checkpoint: dict) -> None:
        """Restore a value of :meth:`get_checkpoint` (possibly read back from an NPZ file).

        Afterwards ``get_checkpoint()`` equals ``checkpoint`` value for value
        (:func:`softsim.state.checkpoint_difference` is None): the collector checks this on
        every resume and refuses a robot that does not restore bit-exactly.

        Raises
        ------
        KeyError or ValueError
            For a checkpoint this robot cannot restore (another robot's, or one written by an
            older version); the collector then starts that trajectory afresh, with a warning.
        """


def missing_methods(robot) -> list[str]:
    """The methods of :class:`Robot` that ``robot`` lacks (or has as non-callables); [] if none."""
    return [name for name in ROBOT_METHODS if not callable(getattr(robot, name, None))]


def pose_to_si(y1_mm: float, y2_mm: float, theta_deg: float) -> tuple:
    """``(y1 mm, y2 mm, theta deg)`` -> ``(y1 m, y2 m, theta rad)``, as the robot's :meth:`~Robot.reset` takes it."""
    return mm_to_m(y1_mm), mm_to_m(y2_mm), deg_to_rad(theta_deg)


def pose_to_mm_deg(state_si) -> np.ndarray:
    """A robot's state ``[y1 m, y2 m, theta rad]`` -> ``array([y1 mm, y2 mm, theta deg])``, theta wrapped to (-180, 180].

    Raises
    ------
    RobotStateError
        If ``state_si`` is not three finite numbers.
    """
    s = np.asarray(state_si, dtype=float)
    if s.shape != (3,) or not np.all(np.isfinite(s)):
        raise RobotStateError(f"the robot returned an invalid state {s!r}; expected 3 finite numbers "
                              "(y1 m, y2 m, theta rad)")
    return np.array([m_to_mm(s[0]), m_to_mm(s[1]), wrap_degrees(rad_to_deg(s[2]))])


class MmDegRobot:
    """A :class:`Robot` driven and read in millimetres and degrees: the stages' one view of a robot.

    Parameters
    ----------
    robot : Robot
        The robot in SI units; it stays available as :attr:`robot`.

    Raises
    ------
    TypeError
        If ``robot`` lacks a method of :class:`Robot` (the message names them), or is already
        an :class:`MmDegRobot` (its poses would be converted twice).
    """

    def __init__(self, robot: Robot):
        if isinstance(robot, MmDegRobot):
            raise TypeError("the robot is already an MmDegRobot (mm and degrees); pass its .robot (SI units)")
        missing = missing_methods(robot)
        if missing:
            raise TypeError(f"{type(robot).__name__} is not a softsim.apps.robot.Robot: it has no "
                            f"{', '.join(missing)} (see docs/recipes/robot.md)")
        self.robot = robot

    def reset(self, y1_mm: float, y2_mm: float, theta_deg: float) -> np.ndarray:
        """Put the robot at rest at ``(y1 mm, y2 mm, theta deg)``; returns :meth:`state`."""
        self.robot.reset(*pose_to_si(y1_mm, y2_mm, theta_deg))
        return self.state()

    def state(self) -> np.ndarray:
        """The pose now, ``array([y1 mm, y2 mm, theta deg])`` (theta in (-180, 180])."""
        return pose_to_mm_deg(self.robot.state())

    def step(self, l1_mm: float, l2_mm: float) -> np.ndarray:
        """One gait step with inputs ``l1``, ``l2`` (mm); returns the pose after it (mm, deg).

        The robot's errors (:class:`~softsim.errors.ActuationError`, ...) pass through;
        :class:`RobotStateError` if the step's state is not three finite numbers.
        """
        return pose_to_mm_deg(self.robot.step(mm_to_m(l1_mm), mm_to_m(l2_mm)).state)

    def get_checkpoint(self) -> dict:
        """The robot's :meth:`Robot.get_checkpoint` (units play no part in it)."""
        return self.robot.get_checkpoint()

    def set_checkpoint(self, checkpoint: dict) -> None:
        """The robot's :meth:`Robot.set_checkpoint`."""
        self.robot.set_checkpoint(checkpoint)
