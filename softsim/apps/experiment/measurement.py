"""The measurement model of a real robot: what separates the simulator's truth from a robot's log.

A real experiment never records the truth: the cable pulls actually applied differ from the
commanded ones (actuator noise, backlash in the drive, lag), and the pose comes from a sensor
(motion capture: about 0.5 mm and 0.5 deg of noise). This module models that chain, step by
step, so that a collection can produce *realistic* data while the clean truth is kept:

Actuation (commanded u_c[k] -> applied u_a[k], per cable, mm)::

    b[k] = backlash(b[k-1], u_c[k])        play of width ``backlash_mm``: the output follows the
                                           command only once the command has moved more than
                                           half the play past it (b[-1] = u_c[0])
    h[k] = (1 - history) b[k] + history h[k-1]     unmodelled history: a first-order lag, so the
                                           step taken at k depends on the previous command
                                           (h[-1] = b[0]); ``history`` in [0, 1)
    u_a[k] = clip(h[k] + actuation_mm * n_a[k], input_low_mm, input_high_mm)

Sensing (true x[k] = (y1, y2, theta) -> measured)::

    y_meas[k] = y_true[k] + sensor_position_mm * n_y[k],
    theta_meas[k] = wrap(theta_true[k] + sensor_angle_deg * n_theta[k])

with n_* independent standard normal draws from ``numpy.random.default_rng([trajectory seed,
seed, stream, k])`` (stream 1: actuation, 2: sensing): a pure function of the settings and the
step index, so a resumed collection draws exactly the noise of an uninterrupted one, and the
actuator state (b, h) is rebuilt by replaying the commanded inputs already on file.

The robot is stepped with u_a; the policy sees what a real controller sees (commanded inputs,
measured states). The CSV holds the measured record in its standard columns (a file that
``softsim train`` treats like a real robot's log) and the truth (u_a and the true states) in the
extra columns of :data:`learning.data.TRUTH_COLUMNS`; the sidecar records these settings under
``"measurement"``. A model with every amplitude zero is *off*: the files are exactly those of a
collection without it (no extra columns).

What a later contact preset (the robot walking on the floor, where friction makes the state after
a step depend on the previous step physically) changes is the robot, not this model: it is a new
``[robot] factory``; ``history`` here stays the actuator-side stand-in for such effects.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from ...errors import ConfigError
from ...units import wrap_degrees

#: Streams of the noise generator (``default_rng([trajectory seed, seed, stream, k])``).
ACTUATION_STREAM, SENSOR_STREAM = 1, 2


@dataclass(frozen=True)
class MeasurementModel:
    """Sensor noise, actuation noise, backlash and lag of a real robot (see the module docstring).

    Attributes
    ----------
    sensor_position_mm : float
        Standard deviation of the noise on y1 and y2 (mm); motion capture ~0.5.
    sensor_angle_deg : float
        Standard deviation of the noise on theta (deg); motion capture ~0.5.
    actuation_mm : float
        Standard deviation of the applied pull around the actuator's output (mm).
    backlash_mm : float
        Width of the play in each cable drive (mm).
    history : float
        Lag factor in [0, 1): the fraction of the previous applied pull that carries over.
    seed : int
        Seed of the noise, combined with each trajectory's own seed.
    """

    sensor_position_mm: float = 0.0
    sensor_angle_deg: float = 0.0
    actuation_mm: float = 0.0
    backlash_mm: float = 0.0
    history: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "seed":
                if isinstance(value, bool) or int(value) != value or value < 0:
                    raise ConfigError(f"measurement seed must be a non-negative integer, got {value!r}")
                continue
            if isinstance(value, bool) or not np.isfinite(float(value)) or float(value) < 0:
                raise ConfigError(f"measurement {f.name} must be a finite number >= 0, got {value!r}")
        if not self.history < 1.0:
            raise ConfigError(f"measurement history must be in [0, 1), got {self.history!r}")

    @property
    def enabled(self) -> bool:
        """Whether any amplitude is non-zero (else the model is the identity)."""
        return any(getattr(self, f.name) > 0 for f in fields(self) if f.name != "seed")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, settings: dict | None) -> "MeasurementModel":
        """From plain settings (``{}`` or None: off); unknown keys raise ConfigError."""
        settings = dict(settings or {})
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(settings) - set(valid))
        if unknown:
            raise ConfigError(f"unknown measurement settings {unknown}; valid: {', '.join(valid)}")
        return cls(**settings)

    # -- noise ----------------------------------------------------------------------------------
    def _normal(self, trajectory_seed: int, stream: int, step: int, size: int) -> np.ndarray:
        rng = np.random.default_rng([int(trajectory_seed), int(self.seed), stream, int(step)])
        return rng.standard_normal(size)

    def sense(self, true_state, step: int, trajectory_seed: int) -> np.ndarray:
        """Measured ``(y1 mm, y2 mm, theta deg)`` of the true state at step ``step``."""
        x = np.asarray(true_state, dtype=float).copy()
        if not (self.sensor_position_mm > 0 or self.sensor_angle_deg > 0):
            return x
        n = self._normal(trajectory_seed, SENSOR_STREAM, step, 3)
        x[:2] += self.sensor_position_mm * n[:2]
        x[2] = wrap_degrees(x[2] + self.sensor_angle_deg * n[2])
        return x

    def actuator(self, low_mm: float, high_mm: float, trajectory_seed: int) -> "Actuator":
        """A fresh :class:`Actuator` (state before step 0) for one trajectory."""
        return Actuator(self, float(low_mm), float(high_mm), int(trajectory_seed))

    def observe(self, states, trajectory_seed: int) -> np.ndarray:
        """Measured states of a whole true sequence (K+1, 3) (the same draws as :meth:`sense`)."""
        states = np.asarray(states, dtype=float)
        return np.array([self.sense(x, k, trajectory_seed) for k, x in enumerate(states)]).reshape(states.shape)

    def actuate(self, commands, low_mm: float, high_mm: float, trajectory_seed: int) -> np.ndarray:
        """Applied pulls (K, 2) of a whole commanded sequence (K, 2)."""
        act = self.actuator(low_mm, high_mm, trajectory_seed)
        commands = np.asarray(commands, dtype=float).reshape(-1, 2)
        return np.array([act.step(u) for u in commands]).reshape(commands.shape)


class Actuator:
    """The stateful actuation chain of one trajectory: backlash, lag, noise, clip (mm).

    Call :meth:`step` once per gait step, in order; its state depends only on the commands so
    far, so replaying them (:meth:`MeasurementModel.actuate`) rebuilds it exactly.
    """

    def __init__(self, model: MeasurementModel, low_mm: float, high_mm: float, trajectory_seed: int):
        self.model, self.low_mm, self.high_mm, self.seed = model, low_mm, high_mm, trajectory_seed
        self.steps = 0
        self._b = None   # backlash output
        self._h = None   # lag output

    def step(self, command_mm) -> np.ndarray:
        """Applied pulls ``(l1, l2)`` mm for the commanded ``(l1, l2)`` mm of the next step."""
        m = self.model
        u = np.asarray(command_mm, dtype=float).reshape(2)
        if self._b is None:
            self._b = u.copy()
        else:
            half = 0.5 * m.backlash_mm
            self._b = np.where(u > self._b + half, u - half, np.where(u < self._b - half, u + half, self._b))
        self._h = self._b.copy() if self._h is None else (1.0 - m.history) * self._b + m.history * self._h
        applied = self._h.copy()
        if m.actuation_mm > 0:
            applied += m.actuation_mm * m._normal(self.seed, ACTUATION_STREAM, self.steps, 2)
        self.steps += 1
        return np.clip(applied, self.low_mm, self.high_mm)
