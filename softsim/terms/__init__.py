"""Terms of the potential energy (the `Term` protocol) and the concrete terms of the core.

Scene components that are terms (:class:`~softsim.forces.Gravity`,
:class:`~softsim.forces.PointLoad`, a force-controlled :class:`~softsim.actuators.Cable`'s
:class:`~softsim.actuators.cable.CableForceTerm`) subclass
:class:`softsim.constraints.PotentialForce`, a :class:`Term` that is also a component. A term's
Hessian is offered as values in a pattern (:mod:`softsim.terms.pattern`) and, optionally, as an
operator (:mod:`softsim.terms.operator`). Recipe for a new term: ``docs/recipes/term.md``.
"""
from .base import ALL_DOFS, Term
from .damping import RayleighDampingTerm
from .elastic import ElasticTerm
from .inertia import InertiaTerm
from .operator import ElementStiffnessOperator, Operator, sum_operators
from .pattern import (Assembled, BlockPattern, DiagonalPattern, ElementBlocks, ElementPattern, ElementStiffness,
                      Pattern)

__all__ = ["Term", "ALL_DOFS", "ElasticTerm", "InertiaTerm", "RayleighDampingTerm", "Pattern", "BlockPattern",
           "DiagonalPattern", "ElementPattern", "ElementBlocks", "ElementStiffness", "Assembled", "Operator",
           "ElementStiffnessOperator", "sum_operators"]
