"""Every implicit step reports an accuracy estimate (its relative residual after its iterations,
inertial force in the scale) and ``converged`` means it met the accuracy the integrator asks for;
misses are warned about once, with a count. The estimate bounds the step's true error against a
converged implicit-Euler step from the same state and grows with it."""
import warnings

import numpy as np
import pytest

from _solver_helpers import cantilever
from softsim.solver import ImplicitEuler, InaccurateStepWarning
from softsim.solver.implicit import ONE_ITERATION_ACCURACY


def beam(E=1e5):
    return cantilever((6, 2, 2), youngs_modulus=E, poisson_ratio=0.3)


def test_the_accuracy_setting_changes_only_the_flags():
    runs = []
    for accuracy in (None, 1e-12):
        scene = beam()
        integrator = ImplicitEuler(scene, 4e-3, rayleigh_mass=1.0, accuracy=accuracy)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InaccurateStepWarning)
            results = integrator.run(5)
        runs.append((scene.positions.copy(), results))
    (x_default, default), (x_strict, strict) = runs
    assert np.array_equal(x_default, x_strict)                         # bit-identical steps
    for a, b in zip(default, strict):
        assert a.accuracy == b.accuracy == a.residual_history[-1] > 0
        assert a.converged == (a.accuracy <= ONE_ITERATION_ACCURACY) and not b.converged


def test_a_run_warns_once_with_the_count_of_steps_that_missed():
    integrator = ImplicitEuler(beam(), 1.6e-2, rayleigh_mass=1.0, accuracy=1e-3)
    with pytest.warns(InaccurateStepWarning) as record:
        results = integrator.run(4)
    assert len(record) == 1
    missed = sum(not r.converged for r in results)
    assert missed >= 1 and f"{missed} of 4 implicit Euler steps missed the accuracy 0.001" in str(record[0].message)
    assert integrator.missed_steps == missed
    assert integrator.worst_accuracy == max(r.accuracy for r in results)


def test_steps_taken_one_by_one_warn_at_the_first_miss_only():
    integrator = ImplicitEuler(beam(), 1.6e-2, rayleigh_mass=1.0, accuracy=1e-3)
    with pytest.warns(InaccurateStepWarning) as record:
        for _ in range(3):
            integrator.step()
    assert len(record) == 1 and "missed_steps" in str(record[0].message)
    assert integrator.missed_steps == 3


def test_a_newton_solve_to_a_tolerance_is_judged_by_that_tolerance():
    integrator = ImplicitEuler(beam(), 1.6e-2, rayleigh_mass=1.0, newton_iterations=20, tolerance=1e-10)
    assert integrator.required_accuracy() == 1e-10
    result = integrator.step()
    assert result.converged and result.accuracy <= 1e-10
    with pytest.raises(ValueError, match="accuracy"):
        ImplicitEuler(beam(), 1e-3, accuracy=-1.0)


def test_the_estimate_bounds_and_tracks_the_true_error_of_the_step():
    """One-iteration steps against converged steps from the same state (checkpoint/restore):
    relative error ‖x₁ − x*‖ / ‖x* − xₙ‖ below the estimate, and larger where it is larger."""
    estimates, errors = [], []
    for dt in (1e-3, 1.6e-2):
        scene = beam()
        integrator = ImplicitEuler(scene, dt, rayleigh_mass=1.0)
        for _ in range(3):
            checkpoint, x_n = integrator.checkpoint(), scene.positions.copy()
            estimate = integrator.step().accuracy
            x_1 = scene.positions.copy()
            integrator.restore(checkpoint)
            integrator.step(options={"max_iterations": 40, "tolerance": 1e-11})
            x_star = scene.positions
            estimates.append(estimate)
            errors.append(np.linalg.norm(x_1 - x_star) / np.linalg.norm(x_star - x_n))
    estimates, errors = np.array(estimates), np.array(errors)
    assert np.all(errors < estimates)
    assert np.corrcoef(np.log(estimates), np.log(errors))[0, 1] > 0.8
    assert errors[3:].min() > 10 * errors[:3].max()                    # dt 16× larger: far larger error
