"""Things attached to a body: the component protocol, fixed regions."""
from .base import Component, Constraint, Dirichlet, PotentialForce
from .fixed import FixedBox, FixedRegion
from .motion import PrescribedMotion, RigidPath

__all__ = ["Component", "PotentialForce", "Constraint", "Dirichlet", "FixedRegion", "FixedBox", "PrescribedMotion", "RigidPath"]
