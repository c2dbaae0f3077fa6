"""Sensitivities of a solved static equilibrium (the implicit function theorem): derivatives of
embedded points' positions and of actuator forces and strokes with respect to actuator forces and
strokes and to material parameters, one solve with the Hessian the static solver factorised.

    S = equilibrium_sensitivity(scene, [(cable, "force")], [PointsOutput(tip), (cable, "stroke")])
    S.jacobian          # (3 + 1, 1): ∂tip/∂tension (m/N), ∂shortening/∂tension (m/N)

An implicit-Euler step's: :func:`step_sensitivity` (:mod:`.dynamics`). See :mod:`.equilibrium` for the equations and what is exact, :mod:`.system` for the solve.
``mode="adjoint"`` gives the same Jacobian with one solve per output row. For any right-hand side
(a calibration's ∂r/∂θ, the density's :func:`density_gradient`) and adjoint vectors of any linear
outputs: :func:`equilibrium_kkt` (:class:`EquilibriumKKT`, :mod:`.kkt`).
"""
from .dynamics import step_sensitivity
from .equilibrium import Sensitivity, equilibrium_sensitivity
from .kkt import EquilibriumKKT, equilibrium_kkt
from .material import density_gradient, lame_derivatives, material_gradient
from .quantities import ActuatorInput, ActuatorOutput, MaterialInput, PointsOutput
from .system import EquilibriumSystem, keep_last_factorization

__all__ = ["equilibrium_sensitivity", "step_sensitivity", "Sensitivity", "ActuatorInput", "ActuatorOutput", "MaterialInput",
           "PointsOutput", "EquilibriumSystem", "keep_last_factorization", "material_gradient", "lame_derivatives",
           "density_gradient", "EquilibriumKKT", "equilibrium_kkt"]
