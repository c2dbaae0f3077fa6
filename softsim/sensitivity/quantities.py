"""What an equilibrium's sensitivity is taken of and with respect to.

Inputs (the columns of the Jacobian):

- :class:`ActuatorInput` ``(actuator, "force")``: a cable's tension (N) or a cavity's pressure
  (Pa), the actuator driven in its force mode; ``(actuator, "stroke")``: a cable's shortening
  (m) or a cavity's volume growth (m³), the actuator held in its constraint mode. Either kind may
  be asked of an actuator in either mode: at a solved equilibrium the force mode at the force the
  constraint holds and the constraint mode at the stroke the force reaches are the same state, so
  the derivative is that of the mode asked for.
- :class:`MaterialInput` ``(region, "youngs_modulus" | "poisson_ratio")``: E (Pa) or ν of one
  region of the body.

Outputs (the rows):

- :class:`PointsOutput`: the positions of :class:`~softsim.embedding.EmbeddedPoints` (3 rows per
  point, x y z, m);
- :class:`ActuatorOutput` ``(actuator, "force" | "stroke")``: an actuator's force (its
  multiplier in the constraint mode) or its stroke.
"""
import numpy as np

from ..actuators.base import ScalarActuator
from ..embedding import EmbeddedPoints

KINDS = ("force", "stroke")
MATERIAL_PARAMETERS = ("youngs_modulus", "poisson_ratio")


def _check_actuator(actuator, kind, what):
    if not isinstance(actuator, ScalarActuator):
        raise TypeError(f"{what} needs a softsim actuator (Cable, PressureCavity, ...), got {type(actuator).__name__}")
    if kind not in KINDS:
        raise ValueError(f"{what} kind must be 'force' or 'stroke', got {kind!r}")


class ActuatorInput:
    """An actuator's force (``"force"``: N or Pa) or stroke (``"stroke"``: m or m³) as an input."""

    def __init__(self, actuator, kind="force"):
        _check_actuator(actuator, kind, "ActuatorInput")
        self.actuator, self.kind = actuator, kind

    @property
    def label(self) -> str:
        a = self.actuator
        return f"{a.name}.{a.force_name if self.kind == 'force' else a.stroke_name}"

    def value(self) -> float:
        """The input's value at the body's current state."""
        return self.actuator.force if self.kind == "force" else self.actuator.stroke


class MaterialInput:
    """Young's modulus (Pa) or Poisson's ratio of one body region as an input."""

    def __init__(self, region, parameter="youngs_modulus"):
        if parameter not in MATERIAL_PARAMETERS:
            raise ValueError(f"MaterialInput parameter must be one of {MATERIAL_PARAMETERS}, got {parameter!r}")
        self.region, self.parameter = int(region), parameter

    @property
    def label(self) -> str:
        return f"region{self.region}.{self.parameter}"


class PointsOutput:
    """The positions of embedded points, rows ``label[i].x/y/z`` (m)."""

    def __init__(self, points, name="points"):
        if not isinstance(points, EmbeddedPoints):
            raise TypeError(f"PointsOutput needs softsim.embedding.EmbeddedPoints, got {type(points).__name__}")
        self.points, self.name = points, str(name)

    @property
    def size(self) -> int:
        return 3 * len(self.points)

    @property
    def labels(self) -> list:
        return [f"{self.name}[{i}].{c}" for i in range(len(self.points)) for c in "xyz"]

    def values(self, x) -> np.ndarray:
        return self.points.positions(x).ravel()


class ActuatorOutput:
    """An actuator's force (``"force"``) or stroke (``"stroke"``) as an output (one row)."""

    size = 1

    def __init__(self, actuator, kind="force"):
        _check_actuator(actuator, kind, "ActuatorOutput")
        self.actuator, self.kind = actuator, kind

    @property
    def labels(self) -> list:
        a = self.actuator
        return [f"{a.name}.{a.force_name if self.kind == 'force' else a.stroke_name}"]

    def values(self, x) -> np.ndarray:
        a = self.actuator
        return np.array([a.force if self.kind == "force" else -a.sign * (a.measure(x) - a.rest_measure)])


def as_input(item):
    """An input from an :class:`ActuatorInput` / :class:`MaterialInput` or an ``(actuator, kind)`` /
    ``(region int, parameter)`` pair."""
    if isinstance(item, (ActuatorInput, MaterialInput)):
        return item
    if isinstance(item, tuple) and len(item) == 2:
        return MaterialInput(*item) if isinstance(item[0], (int, np.integer)) else ActuatorInput(*item)
    raise TypeError(f"a sensitivity input is an ActuatorInput, a MaterialInput or a pair, got {item!r}")


def as_output(item):
    """An output from a :class:`PointsOutput` / :class:`ActuatorOutput`, EmbeddedPoints or an
    ``(actuator, kind)`` pair."""
    if isinstance(item, (PointsOutput, ActuatorOutput)):
        return item
    if isinstance(item, EmbeddedPoints):
        return PointsOutput(item)
    if isinstance(item, tuple) and len(item) == 2:
        return ActuatorOutput(*item)
    raise TypeError(f"a sensitivity output is a PointsOutput, an ActuatorOutput, EmbeddedPoints or a pair, got {item!r}")
