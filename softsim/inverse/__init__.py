"""Inverse actuation (SoftRobots.Inverse): actuator forces that bring effector points to goals on
the nonlinear FEM model, by a QP in actuator space per iteration built from the equilibrium's
sensitivities (:mod:`softsim.sensitivity`).

    solver = InverseSolver(scene, [PositionGoal(tip, target)], [ActuatorBounds(cable, force=(0, 5))])
    result = solver.solve()          # result.status: "reached" | "optimum" | "max_iterations"

Dynamics: :class:`DynamicInverseSolver` (one implicit-Euler step per ``solve``). See :mod:`.solver` for the algorithm, :mod:`.qp` for the QP and its KKT check, ``docs/inverse.md``
for the SoftRobots.Inverse mapping.
"""
from .goals import ActuatorBounds, PositionGoal
from .qp import DEFAULT_BACKEND, QPSolution, kkt_residual, solve_qp
from .solver import DynamicInverseSolver, InverseResult, InverseSolver, InverseStep

__all__ = ["InverseSolver", "DynamicInverseSolver", "InverseResult", "InverseStep", "PositionGoal", "ActuatorBounds", "solve_qp",
           "kkt_residual", "QPSolution", "DEFAULT_BACKEND"]
