"""Inverse actuation benchmark: the cost of one inverse step (the equilibrium's sensitivity, the QP
in actuator space, the forward solve at the forces it chose) against the forward solve alone, on
the same mesh, and the QP backends side by side.

Scenes: the SoftRobots finger (1 cable, ``scenes/finger_inverse.py``; ``--smoke``) and trunk
(8 cables, ``scenes/trunk_inverse.py``; ``--quick``; the full run adds a ~11k-tet trunk), their tips tracking the
scenes' targets with :class:`softsim.inverse.InverseSolver`. For every accepted step it records

- ``sensitivity_s``: :func:`~softsim.sensitivity.equilibrium_sensitivity` reusing the last Newton
  factorisation (refined), and ``fresh_s``: the same with a fresh factorisation (timed at the
  same state, after the step);
- ``qp_s``: the QP (backend ``daqp``), ``forward_s``: the nonlinear re-solve(s) of the step;
- ``ratio``: (sensitivity + QP + forward) / forward, the inverse step's cost in forward solves
  (goal ≤ 1.5), and ``ratio_fresh`` with the fresh factorisation instead.

The table prints medians per scene; the QP problems met are then re-solved with every installed
backend (daqp, proxqp, clarabel, osqp; median time and largest KKT residual).

    python benchmarks/bench_inverse.py --quick --json inverse.json
"""
import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import add_mode_arguments, machine, mode_of, write_json  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BACKENDS = ("daqp", "proxqp", "clarabel", "osqp")


def load_scene(name):
    spec = importlib.util.spec_from_file_location(f"scene_{name}", ROOT / "scenes" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def finger_case(n_targets):
    from softsim.embedding import EmbeddedPoints
    from softsim.inverse import ActuatorBounds, InverseSolver, PositionGoal
    from softsim.units import MM
    m = load_scene("finger_inverse")
    scene, cable, _ = m.build_scene()
    tip = EmbeddedPoints(scene.body.mesh, [np.array(m.TIP_MM) * MM], what="fingertip")
    targets = m.targets(scene, cable, tip, n_targets)[:-1]
    goal = PositionGoal(tip, targets[0])
    solver = InverseSolver(scene, [goal], [ActuatorBounds(cable, force=(0.0, m.MAX_TENSION))])
    return "finger", scene, solver, goal, targets


def trunk_case(n_waypoints, target_tets=None):
    from softsim.inverse import ActuatorBounds, InverseSolver, PositionGoal
    from softsim.units import MM
    m = load_scene("trunk_inverse")
    scene, cables, tip = m.build_scene(target_tets or m.TARGET_TETS)
    for c in cables:
        c.set_tension(0.0)
    scene.solve_static()
    path = m.waypoints(tip.positions(scene.body.positions)[0].copy(), n_waypoints)
    goal = PositionGoal(tip, path[0])
    bounds = [ActuatorBounds(c, force=(0.0, m.MAX_TENSION), stroke=(0.0, m.MAX_STROKE_MM * MM)) for c in cables]
    return "trunk", scene, InverseSolver(scene, [goal], bounds), goal, path


def track(case):
    """Run the case; rows of per-step timings and the QP problems met."""
    from softsim.sensitivity import ActuatorInput, PointsOutput, equilibrium_sensitivity
    name, scene, solver, goal, targets = case
    problems, steps = [], []
    qp_step = solver.qp_step

    def recording(r, A, D, radius):
        sol, problem = qp_step(r, A, D, radius)
        problems.append(problem)
        return sol, problem
    solver.qp_step = recording

    def after_step(step):
        inputs = [ActuatorInput(a, "force") for a in solver.actuators]
        outputs = [PointsOutput(p) for p in solver._points]
        t0 = time.perf_counter()
        equilibrium_sensitivity(scene, inputs, outputs, reuse=False)
        steps.append((step, time.perf_counter() - t0))
    errors = []
    for target in targets:
        goal.set_target(target)
        result = solver.solve(callback=after_step)
        errors.append(goal.distance(scene.body.positions))
    rows = []
    for step, fresh in steps:
        t = step.time
        fwd = t["forward"]
        rows.append({"scene": name, "tets": scene.body.n_tets, "actuators": len(solver.actuators),
                     "sensitivity_s": t["sensitivity"], "how": t["reused"], "fresh_s": fresh, "qp_s": t["qp"],
                     "forward_s": fwd, "ratio": (t["sensitivity"] + t["qp"] + fwd) / fwd,
                     "ratio_fresh": (fresh + t["qp"] + fwd) / fwd})
    return rows, problems, errors


def compare_backends(problems, repeat):
    from softsim.inverse import solve_qp
    import qpsolvers
    out = []
    for backend in BACKENDS:
        if backend not in qpsolvers.available_solvers:
            continue
        times, kkts = [], []
        for problem in problems:
            best = np.inf
            for _ in range(repeat):
                sol = solve_qp(*problem, backend=backend)
                best = min(best, sol.time)
            times.append(best)
            kkts.append(sol.kkt)
        out.append({"backend": backend, "median_ms": 1e3 * float(np.median(times)), "max_kkt": float(np.max(kkts))})
    return out


def main(argv=None):
    parser = add_mode_arguments(argparse.ArgumentParser(description=__doc__.split("\n\n")[0]))
    args = parser.parse_args(argv)
    mode = mode_of(args)
    import softsim
    softsim.init()
    cases = {"smoke": [lambda: finger_case(2)], "quick": [lambda: finger_case(3), lambda: trunk_case(3)],
             "full": [lambda: finger_case(12), lambda: trunk_case(12), lambda: trunk_case(4, target_tets=12000)]}[mode]
    rows, problems, summary = [], [], []
    for make in cases:
        r, p, errors = track(make())
        rows += r
        problems += p
        med = {k: float(np.median([x[k] for x in r])) for k in ("sensitivity_s", "fresh_s", "qp_s", "forward_s",
                                                                   "ratio", "ratio_fresh")}
        summary.append({"scene": r[0]["scene"], "tets": r[0]["tets"], "actuators": r[0]["actuators"], "steps": len(r),
                        "reused": sum(x["how"] == "reused" for x in r), **med,
                        "max_tracking_error_mm": 1e3 * float(np.max(errors))})
    backends = compare_backends(problems, 1 if mode == "smoke" else 5)
    print(f"{'scene':>7} {'tets':>5} {'act':>4} {'steps':>5} {'reused':>6} {'sens ms':>8} {'fresh ms':>9} "
          f"{'qp ms':>6} {'fwd ms':>7} {'ratio':>6} {'ratio fresh':>11} {'err mm':>8}")
    for s in summary:
        print(f"{s['scene']:>7} {s['tets']:>5} {s['actuators']:>4} {s['steps']:>5} {s['reused']:>6} "
              f"{1e3 * s['sensitivity_s']:8.1f} {1e3 * s['fresh_s']:9.1f} {1e3 * s['qp_s']:6.2f} "
              f"{1e3 * s['forward_s']:7.1f} {s['ratio']:6.2f} {s['ratio_fresh']:11.2f} {s['max_tracking_error_mm']:8.4f}")
    print(f"\n{'backend':>9} {'median ms':>10} {'max KKT':>10}   ({len(problems)} QPs)")
    for b in backends:
        print(f"{b['backend']:>9} {b['median_ms']:10.3f} {b['max_kkt']:10.2e}")
    info = machine()
    print(f"\nload average {info['load_average']:.2f} ({info['machine']})")
    write_json(args.json, "bench_inverse", mode, summary, steps=rows, backends=backends, qps=len(problems), **info)


if __name__ == "__main__":
    main()
