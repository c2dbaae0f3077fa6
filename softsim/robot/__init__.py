"""Robot models built from bodies, cables and fixed boxes."""
from .inchworm import PHASES, Inchworm, InchwormParams, StepResult

__all__ = ["Inchworm", "InchwormParams", "StepResult", "PHASES"]
