"""What the inverse solver asks of the body and what it may do: effector goals and actuator bounds
(SoftRobots.Inverse's PositionEffector / EffectorGoal and the min/max force and displacement of
its CableActuator and SurfacePressureActuator)."""
import numpy as np

from ..actuators.base import ScalarActuator
from ..embedding import EmbeddedPoints


class PositionGoal:
    """An embedded point's position goal (SoftRobots' PositionEffector with its EffectorGoal).

    Parameters
    ----------
    points : EmbeddedPoints
        The effector points (e.g. the fingertip).
    index : int
        Which of them this goal is for.
    target : (3,) array
        The goal position, m.
    directions : (k, 3) array, optional
        Only the components along these directions count (SoftRobots' ``useDirections``), e.g.
        ``[[0, 0, 1]]`` for the height alone; default all three axes.
    weight : float
        The goal's weight in the least-squares objective (several goals).
    """

    def __init__(self, points, target, index=0, directions=None, weight=1.0):
        if not isinstance(points, EmbeddedPoints):
            raise TypeError(f"a position goal needs softsim.embedding.EmbeddedPoints, got {type(points).__name__}")
        if not 0 <= int(index) < len(points):
            raise ValueError(f"goal point index {index} out of range for {len(points)} embedded point(s)")
        self.points, self.index = points, int(index)
        self.target = self._vector(target, "target")
        D = np.eye(3) if directions is None else np.atleast_2d(np.asarray(directions, float))
        if D.ndim != 2 or D.shape[1] != 3 or not np.all(np.isfinite(D)) or np.any(np.linalg.norm(D, axis=1) == 0):
            raise ValueError(f"goal directions must be non-zero (k, 3) vectors, got {directions!r}")
        self.directions = D / np.linalg.norm(D, axis=1, keepdims=True)
        if not (np.isfinite(weight) and weight > 0):
            raise ValueError(f"goal weight must be a positive number, got {weight!r}")
        self.weight = float(weight)

    @staticmethod
    def _vector(value, what):
        v = np.asarray(value, float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f"goal {what} must be 3 finite coordinates in m, got {value!r}")
        return v

    def set_target(self, target):
        self.target = self._vector(target, "target")

    def position(self, x) -> np.ndarray:
        """The effector point at positions x, m."""
        return self.points.positions(x)[self.index]

    def error(self, x) -> np.ndarray:
        """The goal's residual D (p − target) (k,), m."""
        return self.directions @ (self.position(x) - self.target)

    def distance(self, x) -> float:
        """|D (p − target)|, m: the goal's tracking error."""
        return float(np.linalg.norm(self.error(x)))


class ActuatorBounds:
    """The range of an actuator's force (N or Pa) and stroke (m or m³) the inverse solver keeps.

    Parameters
    ----------
    actuator : ScalarActuator
    force : (lo, hi)
        Default: a cable's tension [0, ∞) (it cannot push), a cavity's pressure (−∞, ∞).
    stroke : (lo, hi)
        Default: a cable's shortening (−∞, max_shortening] (a bent body may pull cable out of the
        motor: a negative shortening under tension), a cavity's volume growth (−∞, ∞).
    """

    def __init__(self, actuator, force=None, stroke=None):
        if not isinstance(actuator, ScalarActuator):
            raise TypeError(f"actuator bounds need a softsim actuator, got {type(actuator).__name__}")
        self.actuator = actuator
        inf = np.inf
        default_force = (0.0, inf) if actuator.unilateral else (-inf, inf)
        default_stroke = (-inf, getattr(actuator, "max_shortening", inf))
        self.force = self._range(default_force if force is None else force, actuator.force_name)
        self.stroke = self._range(default_stroke if stroke is None else stroke, actuator.stroke_name)
        if actuator.unilateral and self.force[0] < 0:
            raise ValueError(f"{actuator.name}: a {type(actuator).__name__}'s {actuator.force_name} cannot be "
                             f"negative (lower bound {self.force[0]})")

    def _range(self, r, what):
        lo, hi = (float(v) for v in r)
        if np.isnan(lo) or np.isnan(hi) or lo > hi:
            raise ValueError(f"{self.actuator.name}: {what} bounds must be lo <= hi, got {r!r}")
        return lo, hi

    @property
    def bounds_stroke(self) -> bool:
        return bool(np.isfinite(self.stroke[0]) or np.isfinite(self.stroke[1]))
