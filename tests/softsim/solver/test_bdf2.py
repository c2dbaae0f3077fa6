"""BDF2 (``ImplicitEuler(scheme="bdf2")``) is second order in dt on a released beam where
backward Euler is first order, damps the swing less, and repeats bit for bit from a checkpoint."""
import numpy as np
import pytest

from _solver_helpers import cantilever
from softsim.solver import ImplicitEuler

T = 0.04   # s, a quarter of the beam's first period


def released(cells=(6, 2, 2)):
    scene = cantilever(cells, youngs_modulus=1e6, poisson_ratio=0.3)
    scene.solve_static()
    scene.gravity.set((0.0, 0.0, 0.0))
    return scene


def positions_at_T(scheme, n):
    scene = released()
    integrator = ImplicitEuler(scene, T / n, newton_iterations=15, tolerance=1e-11, scheme=scheme)
    integrator.run(n)
    return scene.positions.copy(), integrator


def trajectory(scheme, n):
    """Positions at T/10, 2T/10, ..., T of a run of n steps, (10, vertices, 3) m."""
    scene = released()
    integrator = ImplicitEuler(scene, T / n, newton_iterations=15, tolerance=1e-11, scheme=scheme)
    out = []
    for k in range(n):
        integrator.step()
        if (k + 1) % (n // 10) == 0:
            out.append(scene.positions.copy())
    return np.array(out)


@pytest.mark.slow
def test_bdf2_is_second_order_and_backward_euler_first():
    """RMS error of the trajectory against BDF2 at T/320, dt halved from T/40 to T/80: measured
    ratios 1.92 (Euler) and 2.9 (BDF2; 2.9, 3.5 on the next halvings: the beam's higher modes,
    excited by the release, are resolved only at small dt, so 4 is approached from below)."""
    reference = trajectory("bdf2", 320)
    error = {(s, n): np.sqrt(((trajectory(s, n) - reference) ** 2).mean()) for s in ("euler", "bdf2") for n in (40, 80)}
    assert 1.7 < error["euler", 40] / error["euler", 80] < 2.2, error     # error halves with dt
    assert error["bdf2", 40] / error["bdf2", 80] > 2.5, error             # towards dt²
    assert error["bdf2", 80] < 0.2 * error["euler", 80], error


def test_bdf2_keeps_more_of_the_energy_than_backward_euler():
    (_, euler), (_, bdf2) = positions_at_T("euler", 20), positions_at_T("bdf2", 20)
    e0 = released().body.elastic_energy()
    assert 1 - euler.total_energy() / e0 > 3 * (1 - bdf2.total_energy() / e0) > 0


def test_a_bdf2_run_restored_from_a_checkpoint_repeats_bit_for_bit():
    scene = released()
    integrator = ImplicitEuler(scene, T / 20, rayleigh_mass=1.0, scheme="bdf2")
    integrator.run(3)
    checkpoint = integrator.checkpoint()
    integrator.run(3)
    first = scene.positions.copy()
    integrator.restore(checkpoint)
    integrator.run(3)
    assert np.array_equal(scene.positions, first)
    with pytest.raises(ValueError, match="scheme"):
        ImplicitEuler(scene, 1e-3, scheme="newmark")
