"""step_sensitivity: the derivative of a converged implicit-Euler step's end positions and
multipliers with respect to the step's actuator inputs equals central differences of the step
re-taken from the same checkpoint; a one-iteration (unconverged) step is refused."""
import numpy as np
import pytest

from _sensitivity_scenes import hollow_beam, output_values
from softsim.errors import SolverDivergedError
from softsim.sensitivity import step_sensitivity
from softsim.solver import ImplicitEuler

STEPS = {("cable", "force"): 2e-3, ("cable", "stroke"): 2e-6, ("cavity", "force"): 5.0, ("cavity", "stroke"): 1e-9}


def _moving_beam(beta):
    scene, cable, cavity, tip, _ = hollow_beam()
    integrator = ImplicitEuler(scene, dt=5e-3, rayleigh_mass=1.0, rayleigh_stiffness=beta, newton_iterations=30,
                               tolerance=1e-11, linear_solver="pardiso")
    cavity.set_pressure(1.5e3)
    cable.set_tension(0.2)
    integrator.step()       # in motion
    return scene, cable, cavity, tip, integrator


@pytest.mark.parametrize("beta", [0.0, 0.01])
@pytest.mark.parametrize("kinds", [("force", "force"), ("stroke", "force"), ("force", "stroke")])
def test_step_derivatives_match_central_differences_of_the_step(beta, kinds):
    scene, cable, cavity, tip, integrator = _moving_beam(beta)
    start = integrator.checkpoint()
    velocities = integrator.velocities.copy()
    values = {}
    # the step under test: the actuators held in the asked modes at the values of a plain step
    integrator.step()
    values = {cable: {"force": cable.force, "stroke": cable.stroke}, cavity: {"force": cavity.force, "stroke": cavity.stroke}}
    modes = {cable: kinds[0], cavity: kinds[1]}

    def step_at(moved=None, value=None):
        integrator.restore(start)
        integrator.velocities = velocities.copy()
        for a, kind in modes.items():
            v = value if a is moved else values[a][kind]
            (a.set_force if kind == "force" else a.set_stroke)(v)
        integrator.step()
    outputs = [tip, (cable, "force"), (cable, "stroke"), (cavity, "force"), (cavity, "stroke")]
    step_at()
    S = step_sensitivity(integrator, [(cable, kinds[0]), (cavity, kinds[1])], outputs)
    for j, a in enumerate((cable, cavity)):
        h = STEPS[(a.name, modes[a])]
        res = []
        for v in (values[a][modes[a]] + h, values[a][modes[a]] - h):
            step_at(a, v)
            res.append(output_values(scene, outputs))
        fd = (res[0] - res[1]) / (2 * h)
        for sl in S.rows.values():
            scale = max(np.abs(fd[sl]).max(), np.abs(S.jacobian[sl]).max())
            if scale > 0:
                assert np.abs(S.jacobian[sl, j] - fd[sl]).max() <= 2e-5 * scale + 1e-12, (a.name, S.row_labels[sl])


def test_an_unconverged_one_iteration_step_is_refused():
    scene, cable, cavity, tip, _ = hollow_beam()
    integrator = ImplicitEuler(scene, dt=5e-3, newton_iterations=1)
    cavity.set_pressure(3e3)
    integrator.step()
    with pytest.raises(SolverDivergedError, match="not at a solved equilibrium"):
        step_sensitivity(integrator, [(cavity, "force")], [tip])


def test_material_inputs_with_stiffness_damping_are_refused():
    scene, cable, cavity, tip, integrator = _moving_beam(0.01)
    with pytest.raises(ValueError, match="rayleigh_stiffness"):
        step_sensitivity(integrator, [(0, "youngs_modulus")], [tip])
