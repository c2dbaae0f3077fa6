"""Things attached to a body: the component protocol, fixed regions (all or some components,
symmetry planes), soft attachments."""
from .base import Component, Constraint, Dirichlet, PotentialForce
from .fixed import FixedBox, FixedRegion, SymmetryPlane
from .springs import RestShapeSprings

__all__ = ["Component", "PotentialForce", "Constraint", "Dirichlet", "FixedRegion", "FixedBox", "SymmetryPlane",
           "RestShapeSprings"]
