"""Implicit Euler: without damping the energy of a released beam is nearly conserved for a small
time step (and the loss halves with the step, backward Euler being first order); Rayleigh damping
makes it decay; a damped run under gravity settles to the static solution."""
import numpy as np
import pytest

from _solver_helpers import cantilever, tip_deflection
from softsim.solver import ImplicitEuler

E_BEAM = 1e6  # Pa: first bending period ≈ 0.15 s for the 0.1 m beam


def released_beam():
    """A beam bent by gravity, then gravity switched off: it starts at rest with elastic energy."""
    scene = cantilever((20, 2, 2), youngs_modulus=E_BEAM, poisson_ratio=0.3)
    scene.solve_static()
    scene.gravity.set((0.0, 0.0, 0.0))
    return scene


def energy_history(dt, duration, **damping):
    scene = released_beam()
    integrator = ImplicitEuler(scene, dt, newton_iterations=10, tolerance=1e-10, **damping)
    energies = [integrator.total_energy()]
    for _ in range(round(duration / dt)):
        result = integrator.step()
        assert result.converged
        energies.append(integrator.total_energy())
    return np.array(energies), integrator


def test_undamped_energy_is_nearly_conserved_and_converges_with_dt():
    duration = 0.04  # a quarter period: the elastic energy has mostly turned kinetic
    e_coarse, integrator = energy_history(4e-4, duration)
    e_fine, _ = energy_history(2e-4, duration)
    assert integrator.kinetic_energy() > 0.5 * e_coarse[0]           # it really swung
    loss_coarse, loss_fine = 1 - e_coarse[-1] / e_coarse[0], 1 - e_fine[-1] / e_fine[0]
    assert 0 < loss_fine < loss_coarse < 0.05, (loss_coarse, loss_fine)
    assert 1.6 < loss_coarse / loss_fine < 2.4                       # first order in dt
    assert np.all(np.diff(e_coarse) <= 1e-9 * e_coarse[0])           # backward Euler never gains energy


def test_rayleigh_damping_makes_energy_decay():
    e, _ = energy_history(2e-3, 0.2, rayleigh_mass=5.0, rayleigh_stiffness=1e-3)
    assert np.all(np.diff(e) <= 1e-9 * e[0])
    assert e[-1] < 0.2 * e[0]
    e_undamped, _ = energy_history(2e-3, 0.2)
    assert e_undamped[-1] > 2.5 * e[-1]                              # the decay is the damping's


def test_damped_dynamics_settles_to_the_static_solution():
    static = cantilever((20, 2, 2), youngs_modulus=E_BEAM, poisson_ratio=0.3)
    static.solve_static()
    dynamic = cantilever((20, 2, 2), youngs_modulus=E_BEAM, poisson_ratio=0.3)
    integrator = ImplicitEuler(dynamic, 0.02, rayleigh_mass=20.0, rayleigh_stiffness=2e-3, newton_iterations=5,
                               tolerance=1e-10)
    integrator.run(60)
    assert integrator.time == pytest.approx(1.2)
    scale = tip_deflection(static)
    assert scale > 1e-3
    assert np.abs(dynamic.body.positions - static.body.positions).max() < 1e-4 * scale
    assert np.abs(integrator.velocities).max() < 1e-3 * scale


def test_one_newton_iteration_per_step_is_accepted_unconverged():
    scene = cantilever((10, 1, 1), youngs_modulus=E_BEAM, poisson_ratio=0.3)
    integrator = ImplicitEuler(scene, 0.01, rayleigh_mass=1.0, newton_iterations=1, tolerance=1e-12, accuracy=1e-12)
    with pytest.warns(UserWarning, match="missed the accuracy 1e-12"):
        result = integrator.step()
    assert result.iterations == 1 and not result.converged and result.accuracy > 1e-12
    assert tip_deflection(scene) > 0
    assert np.allclose(integrator.velocities, scene.displacements / 0.01)


def test_invalid_parameters_are_rejected():
    scene = cantilever((10, 1, 1))
    with pytest.raises(ValueError, match="dt"):
        ImplicitEuler(scene, 0.0)
    with pytest.raises(ValueError, match="Rayleigh"):
        ImplicitEuler(scene, 0.01, rayleigh_mass=-1.0)


def test_prescribed_motion_with_stiffness_damping():
    """Moving a fixed region's targets between steps (a driven clamp) works with Rayleigh
    stiffness damping (the targets are applied at the start of the step, where Kₙ is taken)."""
    scene = cantilever((10, 1, 1), youngs_modulus=E_BEAM, poisson_ratio=0.3, gravity=0.0)
    integrator = ImplicitEuler(scene, 0.01, rayleigh_mass=1.0, rayleigh_stiffness=0.01, newton_iterations=5,
                               tolerance=1e-8)
    clamp = scene.clamp
    start = clamp.targets.copy()
    for k in range(1, 6):
        clamp.set_targets(start + np.array([0.0, 0.0, 1e-3 * k]))   # raise the clamp 1 mm per step
        result = integrator.step()
        assert result.converged
    assert np.allclose(scene.body.positions[clamp.vertices], start + [0.0, 0.0, 5e-3])
    tip = np.isclose(scene.body.rest_positions[:, 0], 0.1)
    assert 0 < scene.displacements[tip, 2].mean() < 5e-3     # the free end lags behind the clamp


def test_potential_energy_counts_a_force_controlled_cable():
    """The integrator's potential energy is that of every energy term of the scene: here the
    elastic energy plus gravity plus T·L of a cable under force control (it once left the cable
    out: 0.00058 J reported against the solve's 0.0444 J)."""
    from softsim.actuators import Cable
    scene = cantilever((10, 1, 1), youngs_modulus=E_BEAM, poisson_ratio=0.3)
    pts = np.column_stack([np.linspace(0.095, 0.005, 5), np.zeros(5), np.full(5, 0.003)])
    cable = scene.add(Cable(pts))
    cable.set_tension(2.0)
    integrator = ImplicitEuler(scene, 1e-3, newton_iterations=10, tolerance=1e-10)
    integrator.step()
    x = scene.positions
    expected = scene.body.elastic_energy() + scene.gravity.energy(x) + 2.0 * cable.length
    assert integrator.potential_energy() == pytest.approx(expected, rel=1e-12)
    assert integrator.total_energy() == pytest.approx(expected + integrator.kinetic_energy(), rel=1e-12)
    assert abs(2.0 * cable.length) > 10 * abs(expected - 2.0 * cable.length)   # the cable term dominates


@pytest.mark.parametrize("hessian", ["shift", "auto", "exact"])
def test_the_stiffness_damping_matrix_is_positive_semidefinite(hessian):
    """On a bar bent by a pulled cable some elements are indefinite; the Rayleigh damping matrix
    β Kₙ must still be PSD (no anti-damped modes), whatever Newton's Hessian regularisation
    (with ``hessian="shift"`` it once had 2-4 negative eigenvalues, the lowest −6 N/m)."""
    from softsim.actuators import Cable
    from softsim.body import SoftBody
    from softsim.constraints import FixedBox
    from softsim.material import Material
    from softsim.mesh import beam_mesh
    from softsim.scene import Scene
    scene = Scene(SoftBody(beam_mesh(0.1, 0.02, 0.02, 10, 2), Material(1e5, 0.4)))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    pts = np.column_stack([np.linspace(0.095, 0.005, 7), np.full(7, 0.006), np.full(7, -0.006)])
    cable = scene.add(Cable(pts))
    cable.set_shortening(0.02)
    scene.solve_static()
    body = scene.body
    exact = np.linalg.eigvalsh(body.element_hessians()).min(axis=1)
    assert (exact < -1e-6 * np.abs(exact).max()).sum() > 0, "the test needs indefinite elements"
    integrator = ImplicitEuler(scene, 1e-3, rayleigh_stiffness=0.05, newton_iterations=3, hessian=hessian)
    cable.set_shortening(0.025)
    integrator.step()
    damping = integrator._damping
    K = damping.stiffness_matrix().toarray()
    w = np.linalg.eigvalsh(K)
    assert w.min() >= -1e-12 * w.max()
