"""Things attached to a body: the component protocol, fixed regions."""
from .base import Component, Constraint, Dirichlet, PotentialForce
from .fixed import FixedBox, FixedRegion

__all__ = ["Component", "PotentialForce", "Constraint", "Dirichlet", "FixedRegion", "FixedBox"]
