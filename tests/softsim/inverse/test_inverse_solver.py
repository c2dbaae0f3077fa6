"""InverseSolver: a reachable goal is met on the nonlinear FEM model to 0.1 mm; an unreachable one
ends at the constrained optimum that a brute-force search over the actuator box finds; every step's
QP is optimal (KKT residual) and keeps the force bounds exactly and the stroke bounds on the model."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "sensitivity"))
from _sensitivity_scenes import hollow_beam  # noqa: E402
from softsim.inverse import ActuatorBounds, InverseSolver, PositionGoal, kkt_residual, solve_qp  # noqa: E402

TENSION, PRESSURE = (0.0, 1.0), (-2e3, 2e3)    # N, Pa: the actuator box


@pytest.fixture(scope="module")
def beam():
    scene, cable, cavity, tip, _ = hollow_beam(tolerance=1e-9)
    return scene, cable, cavity, tip


def _rest(scene, cable, cavity):
    cable.set_tension(0.0)
    cavity.set_pressure(0.0)
    scene.solve_static()


def _tip_at(scene, cable, cavity, tip, tension, pressure):
    cable.set_tension(tension)
    cavity.set_pressure(pressure)
    scene.solve_static()
    return tip.positions(scene.body.positions)[0].copy()


def _solver(scene, cable, cavity, tip, target, stroke=None):
    return InverseSolver(scene, [PositionGoal(tip, target)],
                         [ActuatorBounds(cable, force=TENSION, stroke=stroke), ActuatorBounds(cavity, force=PRESSURE)])


def _check_steps(result):
    assert result.steps
    for s in result.steps:
        assert s.kkt <= 1e-8, s
        assert s.force_violation <= 0.0, s


def test_a_reachable_goal_is_met_on_the_fem_model_to_a_tenth_of_a_millimetre(beam):
    scene, cable, cavity, tip = beam
    target = _tip_at(scene, cable, cavity, tip, 0.45, 1.2e3)
    _rest(scene, cable, cavity)
    result = _solver(scene, cable, cavity, tip, target).solve()
    assert result.status == "reached"
    _check_steps(result)
    # an independent forward solve from rest at the forces found
    _rest(scene, cable, cavity)
    reached = _tip_at(scene, cable, cavity, tip, *result.forces)
    assert np.linalg.norm(reached - target) <= 1e-4
    assert np.linalg.norm(reached - target) <= 2 * 1e-5      # the solver's tolerance, on the model


def _objective(p, target):
    return 0.5 * float(np.sum((p - target) ** 2))


def test_an_unreachable_goal_ends_at_the_brute_force_optimum_over_the_actuator_box(beam):
    scene, cable, cavity, tip = beam
    _rest(scene, cable, cavity)
    rest = tip.positions(scene.body.positions)[0].copy()
    target = rest + np.array([-2e-3, 6e-3, 4e-3])       # far beyond what 1 N and 2 kPa reach
    result = _solver(scene, cable, cavity, tip, target).solve()
    assert result.status == "optimum"
    _check_steps(result)
    best = (np.inf, None)   # each solve warm-started from the last (the equilibrium is unique)
    for t in np.linspace(*TENSION, 9):
        for p in np.linspace(*PRESSURE, 9):
            best = min(best, (_objective(_tip_at(scene, cable, cavity, tip, t, p), target), (t, p)))
    # refine the grid around its best cell
    (t0, p0), dt, dp = best[1], (TENSION[1] - TENSION[0]) / 8, (PRESSURE[1] - PRESSURE[0]) / 8
    for t in np.clip(np.linspace(t0 - dt, t0 + dt, 9), *TENSION):
        for p in np.clip(np.linspace(p0 - dp, p0 + dp, 9), *PRESSURE):
            best = min(best, (_objective(_tip_at(scene, cable, cavity, tip, t, p), target), (t, p)))
    assert result.objective <= best[0] * (1 + 1e-6)
    assert abs(result.forces[0] - best[1][0]) <= dt / 8 + 1e-12
    assert abs(result.forces[1] - best[1][1]) <= dp / 8 + 1e-9


def test_a_stroke_bound_holds_on_the_model(beam):
    scene, cable, cavity, tip = beam
    target = _tip_at(scene, cable, cavity, tip, 0.8, 0.0)
    max_shortening = 0.5 * cable.stroke
    _rest(scene, cable, cavity)
    result = _solver(scene, cable, cavity, tip, target, stroke=(0.0, max_shortening)).solve()
    assert result.status == "optimum"
    _check_steps(result)
    assert cable.stroke <= max_shortening * (1 + 1e-3)
    assert cable.stroke >= 0.9 * max_shortening        # the bound is what stops it


def test_the_qp_kkt_residual_detects_a_non_optimal_point():
    P, q = np.array([[2.0, 0.0], [0.0, 1.0]]), np.array([-2.0, -4.0])
    G, h = np.array([[1.0, 1.0]]), np.array([1.0])
    lb, ub = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    import qpsolvers

    backends = [b for b in ("daqp", "clarabel", "proxqp", "osqp") if b in qpsolvers.available_solvers]
    assert "daqp" in backends   # the dependency softsim installs; the others when present
    for backend in backends:
        sol = solve_qp(P, q, G, h, lb, ub, backend)
        assert sol.kkt <= 1e-6, backend
        assert G @ sol.z <= h + 1e-8 and np.all(sol.z <= ub + 1e-8) and np.all(sol.z >= lb - 1e-8)
    assert kkt_residual(P, q, G, h, lb, ub, sol.z + 0.1, sol.multipliers, sol.box_multipliers) > 1e-2


def test_bad_goals_and_bounds_are_refused_with_clear_errors(beam):
    scene, cable, cavity, tip = beam
    with pytest.raises(ValueError, match="target"):
        PositionGoal(tip, [0.0, 1.0])
    with pytest.raises(ValueError, match="index"):
        PositionGoal(tip, [0, 0, 0], index=5)
    with pytest.raises(ValueError, match="cannot be negative"):
        ActuatorBounds(cable, force=(-1.0, 1.0))
    with pytest.raises(ValueError, match="lo <= hi"):
        ActuatorBounds(cavity, force=(1.0, -1.0))
