"""Contact: the IPC barrier between the body's boundary and static obstacles (a plane, a box, any
triangle mesh) and between the body's own boundary faces, CCD in the line search, and smoothed
lagged Coulomb friction per pair of regions. See :mod:`softsim.contact.barrier` and
:mod:`softsim.contact.friction` for the model, its parameters and its guarantees."""
from .barrier import (CCD_FRACTION, BoundarySurface, Contact, IntersectionError, default_activation_distance,
                      default_stiffness)
from .friction import Friction
from .settle import NoStaticEquilibriumError
from .obstacles import MeshObstacle, Obstacle, Plane

__all__ = ["Contact", "Friction", "Plane", "MeshObstacle", "Obstacle", "BoundarySurface", "IntersectionError",
           "default_activation_distance", "default_stiffness", "CCD_FRACTION"]
