"""Actuators: cables embedded in the body, pressurised cavities, all on one
:class:`~softsim.actuators.base.ScalarActuator` base (a measure driven by a force or held by a
constraint)."""
from .base import ActuatorConstraint, ActuatorForceTerm, ActuatorSetting, ScalarActuator
from .cable import Cable
from .cavity_surface import CavitySurface
from .embedding import barycentric_coordinates, embed_points
from .pressure import PressureCavity

__all__ = ["Cable", "CavitySurface", "PressureCavity", "ScalarActuator", "ActuatorForceTerm", "ActuatorConstraint",
           "ActuatorSetting", "embed_points", "barycentric_coordinates"]
