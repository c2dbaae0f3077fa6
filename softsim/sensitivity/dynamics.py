"""The sensitivity of one implicit-Euler step: ∂xₙ₊₁/∂p at fixed (xₙ, vₙ).

A converged backward-Euler step is the minimum of the incremental potential
Φ(x) = E(x) + 1/(2h²)‖x − x̃‖²_M + α/(2h)‖x − xₙ‖²_M + β/(2h)(x − xₙ)ᵀKₙ(x − xₙ)
(:mod:`softsim.solver.implicit`), so its sensitivity is :func:`~.equilibrium.equilibrium_sensitivity`
of the integrator's problem: K gains the inertia and damping Hessians M(1/h² + α/h) and β/h Kₙ,
and the right-hand sides are those of the static case (the inertia and damping terms do not
depend on the actuators). The velocities follow as ∂vₙ₊₁/∂p = (∂xₙ₊₁/∂p)/h.

Exact for a step solved to convergence (``newton_iterations`` and ``tolerance`` that converge:
the default one-iteration SOFA step is not an equilibrium of Φ and is refused by the residual
check). Material inputs are refused with stiffness damping (β > 0), whose Kₙ also depends on the
material (the derivative would miss that term).
"""
from .equilibrium import equilibrium_sensitivity
from .quantities import MaterialInput, as_input


def step_sensitivity(integrator, inputs, outputs, full=False, check=True):
    """∂(outputs at the end of the last step)/∂(inputs of that step) of an
    :class:`~softsim.solver.ImplicitEuler` that has just taken a converged step (same inputs and
    outputs as :func:`~.equilibrium.equilibrium_sensitivity`); returns a
    :class:`~.equilibrium.Sensitivity` (a fresh factorisation: the integrator's step strategy is
    chosen per step and keeps none for it)."""
    inputs = [as_input(i) for i in inputs]
    if integrator.rayleigh_stiffness > 0 and any(isinstance(i, MaterialInput) for i in inputs):
        raise ValueError("step_sensitivity: material inputs need rayleigh_stiffness = 0 (the stiffness damping "
                         "matrix depends on the material too)")
    return equilibrium_sensitivity(integrator.scene, inputs, outputs, reuse=False, full=full, check=check,
                                   newton=integrator.newton)
