"""DynamicInverseSolver: from the state where a known actuation schedule started, tracking the
tip trajectory that schedule produced (one implicit-Euler step per target) meets every target at
the end of its step to 0.1 mm and recovers the schedule (two actuators, a 3-D goal: unique)."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1] / "sensitivity"))
from _sensitivity_scenes import hollow_beam  # noqa: E402
from softsim.inverse import ActuatorBounds, DynamicInverseSolver, PositionGoal  # noqa: E402
from softsim.solver import ImplicitEuler  # noqa: E402

SCHEDULE = [(0.1, 500.0), (0.25, 1000.0), (0.3, 2000.0), (0.2, 2500.0)]   # (tension N, pressure Pa) per step


def test_dynamic_inverse_tracks_a_simulated_trajectory_and_recovers_its_actuation():
    scene, cable, cavity, tip, _ = hollow_beam()
    integrator = ImplicitEuler(scene, dt=2e-2, rayleigh_mass=2.0, newton_iterations=30, tolerance=1e-10,
                               linear_solver="pardiso")
    start = integrator.checkpoint()
    rest = tip.positions(scene.body.positions)[0].copy()
    targets = []
    for t, p in SCHEDULE:
        cable.set_tension(t)
        cavity.set_pressure(p)
        integrator.step()
        targets.append(tip.positions(scene.body.positions)[0].copy())
    moves = [np.linalg.norm(b - a) for a, b in zip([rest] + targets[:-1], targets)]
    assert min(moves) > 1e-4, moves                              # every step moves the tip (m)
    integrator.restore(start)
    cable.set_tension(0.0)
    cavity.set_pressure(0.0)
    goal = PositionGoal(tip, targets[0])
    solver = DynamicInverseSolver(integrator, [goal], [ActuatorBounds(cable, force=(0.0, 1.0)),
                                                       ActuatorBounds(cavity, force=(-5e3, 5e3))], tolerance=1e-7)
    for k, (target, (t, p)) in enumerate(zip(targets, SCHEDULE)):
        goal.set_target(target)
        result = solver.solve()
        assert result.status == "reached", (k, result.status, result.max_error)
        assert integrator.steps == start.steps + k + 1
        assert goal.distance(scene.body.positions) <= 1e-4
        assert all(s.kkt <= 1e-8 and s.force_violation <= 0 for s in result.steps)
        assert abs(cable.tension - t) <= 1e-3 * t and abs(cavity.pressure - p) <= 1e-2 * p, (k, cable.tension, cavity.pressure)
