"""Things attached to a body: the component protocol, fixed regions (all or some components,
symmetry planes), prescribed motion of a region, soft attachments."""
from .base import Component, Constraint, Dirichlet, PotentialForce
from .fixed import FixedBox, FixedRegion, SymmetryPlane
from .motion import PrescribedMotion, RigidPath
from .springs import RestShapeSprings

__all__ = ["Component", "PotentialForce", "Constraint", "Dirichlet", "FixedRegion", "FixedBox", "SymmetryPlane",
           "PrescribedMotion", "RigidPath", "RestShapeSprings"]
