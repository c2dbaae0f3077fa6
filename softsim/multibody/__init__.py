"""Several bodies in one scene: a :class:`BodySet` of concatenated vertices that the solvers see
as one body, adapters that put one body's terms and components into the set's dofs
(:mod:`softsim.multibody.adapters`), and :class:`BodySetTerm`, one term per body side by side
(elasticity, stiffness damping). Contact between the bodies is the IPC barrier over all their
surfaces (:class:`softsim.contact.Contact` attached to the set). See ``docs/multibody.md``."""
from .adapters import OnBodyConstraint, OnBodyDirichlet, OnBodyForce, OnBodyTerm, on_body
from .bodyset import REGION_STRIDE, BodySet
from .overlap import interpenetrations, points_in_tets
from .stacked import BodySetTerm

__all__ = ["BodySet", "BodySetTerm", "OnBodyTerm", "OnBodyForce", "OnBodyConstraint", "OnBodyDirichlet", "on_body",
           "REGION_STRIDE", "interpenetrations", "points_in_tets"]
