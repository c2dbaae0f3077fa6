"""The static solver's watchdog line search: on a cantilever bent far by its own weight (8 g), the
first Newton step from rest stretches the beam (a linearised step cannot rotate it), its energy
rises and a monotone line search cuts it, and every later step with it; full steps get there in
few iterations. The watchdog takes such full steps and goes back only when they do not pay off,
so the static solve with ``watchdog_steps=2`` needs no more than one iteration more than
full-step Newton, and ends at the same equilibrium as the monotone search (the default,
``watchdog_steps=0``, which takes 9 iterations here where full-step Newton takes 5)."""
import numpy as np
import pytest

import softsim
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.material import Material
from softsim.scene import Scene

L, SIDE = 0.1, 0.01   # m


def beam_at(g_factor, cells=(24, 3, 3), watchdog_steps=2, **solver_options):
    """A 0.1 × 0.01 × 0.01 m stable neo-Hookean beam (E = 5 MPa, ν = 0.3, ρ = 1100 kg/m³) clamped
    at x = 0, under ``g_factor`` × 9.81 m/s² along −z (8 g: tip sag ≈ 17 % of the length), its
    static solver with ``watchdog_steps``."""
    mesh = softsim.box_mesh((0, -SIDE / 2, -SIDE / 2), (L, SIDE / 2, SIDE / 2), cells)
    scene = Scene(SoftBody(mesh, Material(5e6, 0.3, 1100.0)), gravity=(0, 0, -9.81 * g_factor),
                  watchdog_steps=watchdog_steps, **solver_options)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1), name="clamp"))
    return scene


def full_step_newton(scene, tolerance=1e-8, max_iterations=40):
    """Plain Newton on the scene's energy: the exact Hessian (Bunch–Kaufman where indefinite),
    the full step every iteration, the solver's own convergence test. Returns the iterations."""
    newton = scene.static_solver.newton
    p, linear = newton.problem, newton.strategy.linear
    u, T, active = p.begin()
    try:
        for it in range(max_iterations + 1):
            energy, g, f_int, f_ext, x = p.evaluate(u)
            vals, jacs = p.constraint_state(x)
            rel = p.residual(g, vals, jacs, T, active, f_int, f_ext)[1]
            if rel <= max(tolerance, p.roundoff_rel):
                return it
            K = p.matrix(p.assemble(x, T, active))
            fact = linear.factorize(K, p.pattern.id)
            if fact.solve is None or (fact.negative_eigenvalues or 0) > 0:
                fact = linear.factorize(K, p.pattern.id, indefinite=True)
            dx, T, active = p.kkt_step(fact, g, vals, jacs, active)
            u = u + dx.reshape(-1, 3)
    finally:
        p.end(u, T, active)
        p.end_solve()
    raise AssertionError(f"full-step Newton did not converge in {max_iterations} iterations")


def tip_sag(scene):
    tip = np.isclose(scene.body.rest_positions[:, 0], L)
    return float(-scene.displacements[tip, 2].mean())


def test_a_beam_at_8_g_takes_at_most_one_iteration_more_than_full_step_newton():
    reference = full_step_newton(beam_at(8.0))
    scene = beam_at(8.0)
    result = scene.solve_static()
    assert result.converged and result.load_steps == 1
    assert result.iterations <= reference + 1, (result.iterations, reference)
    assert result.relaxed_steps >= 1           # the first step was taken in full, though its energy rose


def test_the_watchdog_ends_at_the_equilibrium_of_the_monotone_search():
    monotone = beam_at(8.0, watchdog_steps=0)
    slow = monotone.solve_static()
    watched = beam_at(8.0)
    fast = watched.solve_static()
    assert slow.relaxed_steps == 0 and fast.iterations < slow.iterations
    assert tip_sag(watched) == pytest.approx(tip_sag(monotone), rel=1e-7)
    assert 0.15 * L < tip_sag(watched) < 0.25 * L
    assert fast.energy == pytest.approx(slow.energy, rel=1e-9)


def test_relaxed_steps_that_do_not_pay_off_are_undone():
    """With one relaxed step allowed, the first (whose energy rose) is not yet below the start by
    Armijo's decrease: Newton goes back to the start, takes the backtracking search along that
    step, and still converges to the same equilibrium."""
    monotone = beam_at(8.0, watchdog_steps=0)
    monotone.solve_static()
    scene = beam_at(8.0, watchdog_steps=1)
    result = scene.solve_static()
    assert result.converged and result.watchdog_returns >= 1
    assert tip_sag(scene) == pytest.approx(tip_sag(monotone), rel=1e-7)


def test_the_static_solver_searches_monotonically_by_default():
    mesh = softsim.box_mesh((0, -SIDE / 2, -SIDE / 2), (L, SIDE / 2, SIDE / 2), (24, 3, 3))
    scene = Scene(SoftBody(mesh, Material(5e6, 0.3, 1100.0)), gravity=(0, 0, -9.81 * 8))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1), name="clamp"))
    result = scene.solve_static()
    assert result.converged and result.relaxed_steps == 0 and result.watchdog_returns == 0


def test_one_solve_can_turn_the_watchdog_on_or_off():
    on = beam_at(8.0, watchdog_steps=0).solve_static(options={"watchdog_steps": 2})
    off = beam_at(8.0, watchdog_steps=2).solve_static(options={"watchdog_steps": 0})
    assert on.relaxed_steps >= 1 and off.relaxed_steps == 0 and on.iterations < off.iterations


def test_a_negative_watchdog_is_an_error():
    with pytest.raises(ValueError, match="watchdog_steps"):
        beam_at(1.0, watchdog_steps=-1).solve_static()
    with pytest.raises(ValueError, match="watchdog_steps"):
        beam_at(1.0).solve_static(options={"watchdog_steps": -1})
