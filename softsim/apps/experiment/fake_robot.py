"""An analytic stand-in for the inchworm, for tests and demos of the experiment pipeline.

``FakeInchworm`` is a :class:`softsim.apps.robot.Robot` like the inchworm (``reset``, ``state``,
``step``, ``get_checkpoint``, ``set_checkpoint``) but has no mesh: one gait step with cable pulls ``l1, l2`` (m) turns the body by
``dtheta = turn_gain * (l1 - l2) / width`` and advances it by a stride that grows with the mean
pull and saturates, along the mean heading of the step::

    stride = stride_gain * s * (1 - 0.5 * s / saturation_m),  s = (l1 + l2) / 2
    dy     = R(theta + dtheta / 2) @ (stride, 0)

so the increments have exactly the structure the paper learns, ``dx = f(l1, l2, theta)``
(eq 10). It is selected with ``[robot] factory = "fake"``; its parameters go in ``[robot] params``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, fields
from types import SimpleNamespace

import numpy as np

from ...errors import ActuationError, ConfigError, SolverDivergedError
from ...units import wrap_radians


@dataclass(frozen=True)
class FakeInchwormParams:
    """Parameters of :class:`FakeInchworm` (SI units).

    Attributes
    ----------
    stride_gain : float
        Stride per metre of mean cable pull at small pulls (dimensionless).
    saturation_m : float
        Mean pull (m) at which the stride stops growing.
    turn_gain : float
        Turn per unit of ``(l1 - l2) / width`` (rad).
    width_m : float
        Distance between the cables (m).
    max_pull_m : float
        Largest accepted pull (m); larger or negative pulls raise :class:`ActuationError`.
    step_delay_s : float
        Sleep per step (s), to emulate the simulator's cost in demos and interruption tests.
    fail_at_step : int
        Step index (0-based, counted since construction or the last checkpoint's step count)
        at which ``step`` raises :class:`SolverDivergedError`; -1 never.
    """

    stride_gain: float = 0.6
    saturation_m: float = 0.03
    turn_gain: float = 1.0
    width_m: float = 0.08
    max_pull_m: float = 0.05
    step_delay_s: float = 0.0
    fail_at_step: int = -1


class FakeInchworm:
    """Analytic inchworm: a :class:`softsim.apps.robot.Robot` like :class:`softsim.apps.inchworm.Inchworm` (state in m, m, rad)."""

    def __init__(self, params: FakeInchwormParams | None = None):
        self.params = params or FakeInchwormParams()
        self._state = np.zeros(3)
        self._steps = 0

    def reset(self, y1: float = 0.0, y2: float = 0.0, theta: float = 0.0) -> np.ndarray:
        """Place the body at ``(y1, y2)`` m with heading ``theta`` rad."""
        self._state = np.array([y1, y2, theta], dtype=float)
        self._steps = 0
        return self.state()

    def state(self) -> np.ndarray:
        """``[y1 m, y2 m, theta rad]``."""
        return self._state.copy()

    def step(self, l1: float, l2: float):
        """One gait step with cable pulls ``l1, l2`` (m); returns an object with ``.state``, ``.info``."""
        p = self.params
        for name, value in (("l1", l1), ("l2", l2)):
            if not np.isfinite(value) or value < 0.0 or value > p.max_pull_m:
                raise ActuationError(f"{name} = {value!r} m is outside [0, {p.max_pull_m}] m")
        if self._steps == p.fail_at_step:
            raise SolverDivergedError(f"fake robot: configured failure at step {self._steps}")
        t0 = time.perf_counter()
        if p.step_delay_s > 0:
            time.sleep(p.step_delay_s)
        y1, y2, theta = self._state
        mean_pull = 0.5 * (l1 + l2)
        stride = p.stride_gain * mean_pull * (1.0 - 0.5 * mean_pull / p.saturation_m)
        dtheta = p.turn_gain * (l1 - l2) / p.width_m
        heading = theta + 0.5 * dtheta
        self._state = np.array([y1 + stride * np.cos(heading), y2 + stride * np.sin(heading),
                                wrap_radians(theta + dtheta)])
        self._steps += 1
        return SimpleNamespace(state=self.state(), info={"wall_s": time.perf_counter() - t0, "iterations": 0})

    def get_checkpoint(self) -> dict:
        """Full state as arrays (restores bit-exactly with :meth:`set_checkpoint`)."""
        return {"state": self._state.copy(), "steps": np.array(self._steps)}

    def set_checkpoint(self, checkpoint: dict) -> None:
        """Restore a state saved by :meth:`get_checkpoint`."""
        self._state = np.array(checkpoint["state"], dtype=float).copy()
        self._steps = int(checkpoint["steps"])


def make_fake_robot(settings: dict) -> FakeInchworm:
    """Build a :class:`FakeInchworm` from ``[robot] params`` (``target_tets``, ``mode`` are ignored)."""
    params = dict(settings.get("params", {}))
    valid = [f.name for f in fields(FakeInchwormParams)]
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ConfigError(f"unknown fake-robot params {unknown}; valid params: {', '.join(valid)}")
    return FakeInchworm(FakeInchwormParams(**params))
