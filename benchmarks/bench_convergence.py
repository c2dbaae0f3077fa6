"""Mesh convergence against cost: the cantilever and the inchworm gait, linear vs quadratic tets.

Two studies, each printing a Pareto table (error, cost, DOFs; the configurations no other beats on
both error and cost are marked ``*``):

* **cantilever** (the scene's beam, ``scenes/cantilever.py``): tip deflection against Timoshenko and
  against the Richardson extrapolation of the finest quadratic meshes, linear and quadratic tets on
  the same box meshes, with the fitted rates (:mod:`bench_cantilever_convergence` does the solves).
* **gait**: the inchworm's five regression inputs (``tests/regression/references.json``:
  (l1, l2) = (10, 10), (30, 30), (25, 5), (5, 25), (18, 27) mm), one gait step each from rest, on
  the shipped meshes (target 600, 2,000, 3,000, 4,000, 6,000, 20,000 tets) with linear tets and
  on the quadratic (10-node) versions of the coarse ones (``softsim.mesh.to_quadratic``; the body
  is polyhedral, so no node moves when snapped to its surface). Errors are against the finest
  mesh run (quadratic, tolerance 1e-8, the mesh-converged reference): Δy = |(Δy1, Δy2) − ref| over
  the reference step length |(Δy1, Δy2)_ref| (%), Δθ in degrees, the two cable tensions after the
  pull (%, relative); the worst of the five inputs is shown. Cost: the median wall time of a gait
  step over random inputs (l1, l2 uniform in [0, 30] mm) with the robot's default warm start, the
  configurations stepped in turn with the same inputs (interleaved, so a load change hits all
  alike), and the ratio to today's default (linear, shipped 3,000-target mesh).

The issue's targets: every gait output within 2 % (Δy relative to the step length) and Δθ within
0.5° of the converged reference, the tensions within 5 %, a step no slower than today's default
(50 ms on the reference machine, which runs the gait 2.5-3× faster than this 2-core one). The
script ends with the cheapest configuration that meets them.

    python benchmarks/bench_convergence.py [--smoke | --quick] [--json PATH] [--part cantilever|gait|all]
                                           [--robot inchworm|floor|floor-friction] [--steps N] [--reference TARGET] [--configs 1:600,2:2000,...]
                                           [--continuation N] [--reference-cache PATH]

``--robot floor`` runs the gait study on the robot standing on the floor (fixed boxes; ``floor-friction``:
the friction legs): every step cold from the settled body, its cost that of the accuracy steps, a
mirrored input (5, 25) read off (25, 5) (the meshes are mirror symmetric). ``--quick`` there: linear
600 and 3,000 against linear 4,000 on (25, 5) mm (under a minute); full: linear 600-6,000 and quadratic
2,000-4,000 against quadratic 6,000 on the five inputs (hours on the loaded 2-core machine: pass
``--configs`` / ``--reference`` / ``--inputs``; docs/floor_convergence.md has the study).

``--continuation 3`` reaches every accuracy pull from rest in three increments along the straight
path (l1, l2) · t: at large asymmetric pulls the body has more than one equilibrium, and a single
cold pull lands on another branch on some meshes (linear 4,000, (25, 5) mm: Δy2 −17.7 mm, against
−8.8 mm along the path and with the robot's library). ``--steps 0`` takes the cost from those
accuracy steps (not interleaved) instead of separate timed steps. The study of issue 11 (loaded
2-core machine)::

    python benchmarks/bench_convergence.py --quick --part gait --steps 0 --continuation 3 --reference 6000 \
        --configs 1:600,1:2000,1:3000,1:4000,1:6000,1:20000,2:2000,2:600 --reference-cache ref.json

``--smoke``: two coarse cantilever meshes per order; the gait on the coarsest linear mesh for a
3 mm pull (the quadratic robot is tested in tests/apps/inchworm/test_inchworm_quadratic.py), against the linear default, no warm start (seconds; the numbers mean
little). ``--quick`` (under a minute, on a loaded 2-core machine too: 57 s at load average 11,
18 s of CPU): three cantilever meshes per order; the gait on linear 600 / 2,000 / 3,000 against
linear 6,000 for two inputs, (10, 10) and (25, 5) mm, 3 timed steps; pulls start from the rest
shape (no library is built), releases from their answer (the rest shape on the rear foot), so the
cost is that of a cold pull (the robot's 7 × 7 library cuts the pull's iterations). It shows the
linear meshes' convergence, not the quadratic elements' (a cold quadratic gait step takes 10-30 s
here): ``--configs`` and ``--reference`` add them. Full: every shipped size
linear, quadratic 600 / 2,000 / 3,000 / 4,000, reference quadratic 6,000 (``--reference 20000`` for
the finest), 20 timed steps with the robot's 7 × 7 library. The quick and full runs take long on
quadratic meshes (each library is built once, by continuation, and cached on disk).
"""
import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import add_mode_arguments, mode_of, write_json  # noqa: E402

#: The regression inputs of tests/regression/references.json, (l1, l2) in mm.
INPUTS_MM = [(10, 10), (30, 30), (25, 5), (5, 25), (18, 27)]
#: The issue's targets: Δy (% of the step length), Δθ (deg), tension (%), cost (× today's default).
TARGETS = {"dy_percent": 2.0, "dtheta_deg": 0.5, "tension_percent": 5.0, "cost_ratio": 1.0}
#: Relative residual of the reference's solves (1e-9 stalls in the quadratic 3,000 mesh's one-sided 30 mm pull).
REFERENCE_TOLERANCE = 1e-8
#: Today's default robot: linear tets on the shipped 3,000-target mesh.
DEFAULT = (1, 3000)

#: (element order, shipped target tets) of each mode's gait configurations, and its reference.
#: ``library``: the warm-start library's grid of the compared robots (None: no warm start; 7 is the
#: robot's default; "rest": a library of rest shapes, so pulls start cold from the rest shape and
#: releases warm from the rest shape placed on the rear foot); ``max_mm``: the range of the timed
#: steps' random inputs.
GAIT = {"smoke": {"configs": [(1, 600)], "reference": (1, 3000), "inputs": [(3, 3)], "library": None,
                  "max_mm": 3.0},
        "quick": {"configs": [(1, 600), (1, 2000), (1, 3000)], "reference": (1, 6000),  # (under a minute)
                  "inputs": [(10, 10), (25, 5)], "library": "rest", "max_mm": 30.0},
        "full": {"configs": [(1, 600), (1, 2000), (1, 3000), (1, 4000), (1, 6000), (1, 20000),
                             (2, 600), (2, 2000), (2, 3000), (2, 4000)], "reference": (2, 6000), "inputs": INPUTS_MM,
                 "library": 7, "max_mm": 30.0}}
#: The same study of the robot on the floor (``--robot floor``: fixed boxes, ``floor-friction``:
#: friction legs; :class:`~softsim.apps.inchworm.floor.FloorInchworm`), every step cold from the
#: settled body (no warm-start library: a quadratic mesh's would take 25 cold steps to build), its
#: cost the median of the accuracy steps themselves.
FLOOR_GAIT = {"smoke": {"configs": [(1, 600)], "reference": (1, 600), "inputs": [(5, 5)], "library": None,
                        "max_mm": 5.0},
              "quick": {"configs": [(1, 600), (1, 3000)], "reference": (1, 4000),  # (under a minute)
                        "inputs": [(25, 5)], "library": None, "max_mm": 30.0},
              "full": {"configs": [(1, 600), (1, 2000), (1, 3000), (1, 4000), (1, 6000), (2, 2000), (2, 3000),
                                   (2, 4000)], "reference": (2, 6000), "inputs": INPUTS_MM, "library": None,
                       "max_mm": 30.0}}
#: ``--robot`` -> the floor robot's contact mode (None: the robot without a floor).
ROBOTS = {"inchworm": None, "floor": "fixed-box", "floor-friction": "friction"}
CANTILEVER = {"smoke": [(10, 1, 1), (20, 2, 2)], "quick": [(10, 1, 1), (20, 2, 2), (30, 3, 3)],
              "full": [(10, 1, 1), (20, 2, 2), (30, 3, 3), (40, 4, 4), (60, 6, 6), (80, 8, 8)]}


def label(order, target):
    return f"{'linear' if order == 1 else 'quadratic'} {target}"


def pareto(rows, error_key, cost_key):
    """Mark ``row["pareto"]``: no other row has both a smaller-or-equal error and cost (one strictly)."""
    for r in rows:
        r["pareto"] = not any(o is not r and o[error_key] <= r[error_key] and o[cost_key] <= r[cost_key]
                              and (o[error_key] < r[error_key] or o[cost_key] < r[cost_key]) for o in rows)
    return rows


# ------------------------------------------------------------------ cantilever
def cantilever_study(mode):
    from bench_cantilever_convergence import cantilever_tip, convergence_rows

    for order in (1, 2):  # compile both elements' kernels first: the timings are of solves
        cantilever_tip((2, 1, 1), order)
    rows, summary = convergence_rows(CANTILEVER[mode])
    for r in rows:
        r["abs_error_percent"] = 100 * abs(r["error_vs_reference"])
        r["solve_ms"] = 1e3 * r["solve_s"]
    pareto(rows, "abs_error_percent", "solve_ms")
    print(f"cantilever (scenes/cantilever.py, nu = {rows[0]['poisson_ratio']:g}): tip deflection vs DOFs")
    print(f"{'':1s} {'elements':>9s} {'cells':>8s} {'dofs':>7s} {'vs Timoshenko':>14s} {'vs 3-D ref':>11s} "
          f"{'build+solve ms':>15s}")
    for r in sorted(rows, key=lambda r: r["solve_ms"]):
        print(f"{'*' if r['pareto'] else ' '} {'linear' if r['order'] == 1 else 'quadratic':>9s} {r['cells']:>8s} "
              f"{r['dofs']:>7d} {100 * r['error_vs_timoshenko']:>+13.3f}% {100 * r['error_vs_reference']:>+10.3f}% "
              f"{r['solve_ms']:>15.0f}")
    print(f"3-D reference (Richardson, quadratic, p = {summary['reference_order_p']:.2f}) = Timoshenko "
          f"{100 * summary['reference_vs_timoshenko']:+.3f}%; fitted rates in h: "
          + ", ".join(f"{'linear' if o == 1 else 'quadratic'} {summary[f'rate_h_order{o}']:.2f}" for o in (1, 2)))
    return rows, summary


# ------------------------------------------------------------------ gait
def make_robot(order, target, rest_library=False, contact_mode=None, **overrides):
    """The inchworm on the shipped mesh of ``target`` tets with elements of ``order`` (with
    ``contact_mode``: on the floor, :class:`~softsim.apps.inchworm.floor.FloorInchworm`, cold). With
    ``rest_library`` its warm-start library holds only rest shapes (nothing is solved to build it):
    every pull starts from the rest shape (as without warm start) and every release from the rest
    shape placed on the rear foot, which is its answer (a cold release takes 70-100 Newton iterations)."""
    from softsim.apps.inchworm import Inchworm, InchwormParams
    from softsim.units import MM
    if contact_mode is not None:
        from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
        overrides.pop("warm_start", None)
        return FloorInchworm(InchwormParams(target_tets=target, element_order=order, **overrides),
                             FloorParams(contact_mode=contact_mode))
    robot = Inchworm(InchwormParams(target_tets=target, element_order=order, **overrides))
    if rest_library:
        grid = np.array([0.0, robot.params.max_shortening_mm * MM])
        robot._library = (grid, np.broadcast_to(robot.mesh.vertices, (2, 2) + robot.mesh.vertices.shape).copy())
        robot.library_source = "rest shapes (benchmark)"
    return robot


def continued_pull(robot, l1, l2, increments):
    """The pulled shape at ``(increments - 1) / increments`` of (l1, l2) m, reached from rest by
    continuation along the straight path (front fixed at the rest placement); the robot is left
    reset. The body has more than one equilibrium at large asymmetric pulls (a cold pull from
    rest to (25, 5) mm lands on another branch on some meshes: Δy2 −17.7 mm against −8.8 mm along
    a path), so the study follows the path the motors take."""
    robot.reset()
    if hasattr(robot, "floor_params") and robot.floor_params.contact_mode == "fixed-box":
        robot.rear.disable()
        robot._set_down(robot.front)       # as the gait's first phase holds it
    for t in np.arange(1, increments) / increments:
        robot.cables[0].set_shortening(t * l1)
        robot.cables[1].set_shortening(t * l2)
        robot.scene.solve_static(f"continuation {t:.2f} of ({l1 * 1e3:g}, {l2 * 1e3:g}) mm: ")
    shape = robot.body.positions.copy()
    robot.reset()
    return shape


def gait_outputs(robot, inputs_mm, times=None, increments=1, mirror=False):
    """(Δy1 mm, Δy2 mm, Δθ deg, T_left N, T_right N) of one step from rest for each input, (k, 5);
    a pull the mesh cannot reach gives a row of NaN (and says so). ``times``: a list that gets
    each step's wall time (s). ``increments`` > 1: the pull is reached by continuation
    (:func:`continued_pull`; its time is counted in the step's). ``mirror``: an input whose mirror
    image (l2, l1) came earlier is not solved but read off it, (Δy1, −Δy2, −Δθ, T_right, T_left):
    the shipped meshes are mirror symmetric, and the floor robot's mirrored steps agree to 1e-6 mm
    (tests/apps/inchworm/test_floor_physics.py)."""
    from softsim.errors import ActuationError, SolverDivergedError
    from softsim.units import MM
    out = []
    for l1, l2 in inputs_mm:
        done = [tuple(i) for i in inputs_mm[:len(out)]]
        if mirror and l1 != l2 and (l2, l1) in done:
            v = out[done.index((l2, l1))]
            out.append([v[0], -v[1], -v[2], v[4], v[3]])
            continue
        robot.reset()
        s0 = robot.state()
        try:
            t0 = time.perf_counter()
            if increments > 1:
                shape = continued_pull(robot, l1 * MM, l2 * MM, increments)
                if hasattr(robot, "floor_params"):   # the floor robot's pull starts from its guess
                    robot.floor_params.warm_start = True
                    robot._prepare_guesses = lambda a, b, shape=shape: robot._guesses.update(pull=shape)
                else:
                    robot._pull_guess = lambda a, b, shape=shape: shape  # the step's pull starts there
            r = robot.step(l1 * MM, l2 * MM)
            wall = time.perf_counter() - t0
        except (ActuationError, SolverDivergedError) as exc:
            print(f"  step ({l1:g}, {l2:g}) mm failed: {str(exc)[:160]}", flush=True)
            out.append([np.nan] * 5)
            continue
        finally:
            robot.__dict__.pop("_pull_guess", None)
            if robot.__dict__.pop("_prepare_guesses", None) is not None:
                robot.floor_params.warm_start = False
        s1 = r.state
        if times is not None:
            times.append(wall)
        out.append([(s1[0] - s0[0]) / MM, (s1[1] - s0[1]) / MM, np.degrees(s1[2] - s0[2]), *r.info["tensions"]])
    return np.array(out)


def gait_errors(values, reference):
    """Worst-input errors of ``values`` against ``reference`` (both (k, 5), see :func:`gait_outputs`)."""
    step = np.linalg.norm(reference[:, :2], axis=1)
    dy = np.linalg.norm(values[:, :2] - reference[:, :2], axis=1) / step
    dtheta = np.abs(values[:, 2] - reference[:, 2])
    t_ref = reference[:, 3:]
    carrying = t_ref > 1e-3 * np.nanmax(t_ref)  # a slack cable has no relative error
    tension = np.abs(values[:, 3:] - t_ref)[carrying] / t_ref[carrying]
    worst = lambda e: float(np.max(e)) if np.all(np.isfinite(e)) else float("inf")  # noqa: E731  (a failed pull: inf)
    return {"dy_percent": 100 * worst(dy), "dtheta_deg": worst(dtheta), "tension_percent": 100 * worst(tension)}


def timed_steps(robots, steps, max_mm=30.0, seed=0):
    """Median wall time (ms) of a gait step per robot, all robots stepped in turn with the same
    random inputs in [0, max_mm] mm (interleaved), each robot's first step (library, kernels) not timed."""
    from softsim.units import MM
    rng = np.random.default_rng(seed)
    inputs = rng.uniform(0, max_mm * MM, (steps + 1, 2))
    times = {k: [] for k in robots}
    from softsim.errors import ActuationError
    for i, (l1, l2) in enumerate(inputs):
        for k, robot in robots.items():
            try:
                r = robot.step(l1, l2)
            except ActuationError as exc:  # a pull the mesh cannot reach: say so, time the others
                print(f"  {label(*k)}: step ({l1 / MM:.1f}, {l2 / MM:.1f}) mm failed: {str(exc)[:160]}", flush=True)
                continue
            if i:
                times[k].append(r.info["time"])
    return {k: 1e3 * float(np.median(v)) if v else float("nan") for k, v in times.items()}


def reference_outputs(spec, inputs, ref_key, cache=None):
    """The reference's outputs (see :func:`gait_outputs`) and a description; with ``cache`` (a JSON
    path) read from it when it holds the same configuration, inputs and tolerance, else computed
    and written there (the reference is the longest part of a run)."""
    import json
    wanted = {"configuration": label(*ref_key), "inputs_mm": [list(map(float, i)) for i in inputs],
              "tolerance": REFERENCE_TOLERANCE}  # (every mode solves the reference the same way)
    if cache is not None and Path(cache).is_file():
        stored = json.loads(Path(cache).read_text())
        if all(stored.get(k) == v for k, v in wanted.items()):
            print(f"reference {stored['configuration']} read from {cache}", flush=True)
            return np.array(stored["outputs"], float), stored
    t0 = time.perf_counter()
    # the reference: pulls from the rest shape, releases from their answer (see make_robot)
    ref_robot = make_robot(*ref_key, rest_library=spec["library"] is not None, tolerance=REFERENCE_TOLERANCE,
                           warm_start=spec["library"] is not None)
    reference = gait_outputs(ref_robot, inputs)
    ref_info = {**wanted, "order": ref_key[0], "target_tets": ref_key[1], "tets": ref_robot.mesh.n_tets,
                "dofs": ref_robot.body.n_dofs, "wall_s": time.perf_counter() - t0, "outputs": reference.tolist()}
    if cache is not None:
        Path(cache).write_text(json.dumps(ref_info, indent=1) + "\n")
    return reference, ref_info


def _cache_file(folder, key, inputs, contact_mode, increments):
    import hashlib
    tag = repr((label(*key), [list(map(float, i)) for i in inputs], contact_mode, increments)).encode()
    return Path(folder) / f"{label(*key).replace(' ', '_')}-{hashlib.sha256(tag).hexdigest()[:12]}.json"


def _cached(folder, key, inputs, contact_mode, increments):
    """A configuration's outputs stored by :func:`_store` for the same inputs, robot and
    continuation, or None."""
    import json
    path = _cache_file(folder, key, inputs, contact_mode, increments)
    return json.loads(path.read_text()) if path.is_file() else None


def _store(folder, key, inputs, contact_mode, increments, record):
    import json
    Path(folder).mkdir(parents=True, exist_ok=True)
    _cache_file(folder, key, inputs, contact_mode, increments).write_text(json.dumps(record, indent=1) + "\n")


def gait_study(mode, steps, reference_target=None, configs=None, reference_cache=None, increments=1,
               contact_mode=None, outputs_cache=None):
    spec = GAIT[mode] if contact_mode is None else FLOOR_GAIT[mode]
    inputs = spec["inputs"]
    warm = ({"warm_start": False} if spec["library"] is None else {"rest_library": True} if spec["library"] == "rest"
            else {"warm_start": True, "warm_start_grid": spec["library"]})
    if contact_mode is not None:
        warm["contact_mode"] = contact_mode

    def solve(key):
        """(outputs, step times s, sizes, setup + accuracy s, robot or None) of a configuration."""
        t0 = time.perf_counter()
        found = None if outputs_cache is None else _cached(outputs_cache, key, inputs, contact_mode, increments)
        if found is not None:   # solved by another run (--outputs-cache): its outputs and step times
            print(f"{label(*key)} read from {outputs_cache}", flush=True)
            return np.array(found["outputs"], float), found["step_times_s"], found, found["setup_and_accuracy_s"], None
        robot = make_robot(*key, **warm)
        times = []
        values = gait_outputs(robot, inputs, times, increments, mirror=contact_mode is not None)  # (warm start: builds or loads the library first)
        startup = time.perf_counter() - t0
        stored = {"tets": robot.mesh.n_tets, "nodes": robot.mesh.n_vertices, "dofs": robot.body.n_dofs}
        if outputs_cache is not None:
            _store(outputs_cache, key, inputs, contact_mode, increments,
                   {**stored, "outputs": values.tolist(), "step_times_s": times, "setup_and_accuracy_s": startup})
        return values, times, stored, startup, robot

    ref_key = spec["reference"] if reference_target is None else (2, int(reference_target))
    if contact_mode is None:
        reference, ref_info = reference_outputs(spec, inputs, ref_key, reference_cache)
    else:   # the floor robot's reference: solved as the others are, at the robot's tolerance
        reference, _, sizes, wall, _ = solve(ref_key)
        ref_info = {"configuration": label(*ref_key), "order": ref_key[0], "target_tets": ref_key[1],
                    "tets": sizes["tets"], "dofs": sizes["dofs"], "wall_s": wall, "outputs": reference.tolist(),
                    "inputs_mm": [list(map(float, i)) for i in inputs], "tolerance": 1e-6, "floor": contact_mode,
                    "continuation": increments}
    print(f"reference {ref_info['configuration']}: {ref_info['tets']} tets, {ref_info['dofs']} dofs, "
          f"{ref_info['wall_s']:.0f} s; (dy1 mm, dy2 mm, dth deg, T_left N, T_right N) per input:", flush=True)
    for (l1, l2), v in zip(inputs, reference):
        print(f"  {l1:>4.0f},{l2:>3.0f} mm: " + " ".join(f"{x:10.5f}" for x in v), flush=True)
    robots, rows, accuracy_times = {}, [], {}
    for key in configs or spec["configs"]:
        values, accuracy_times[key], stored, startup, robot = solve(key)
        if steps:
            robots[key] = robot if robot is not None else make_robot(*key, **warm)
        rows.append({"robot": "inchworm" if contact_mode is None else f"floor robot ({contact_mode})",
                     "configuration": label(*key), "order": key[0], "target_tets": key[1], "tets": stored["tets"],
                     "nodes": stored["nodes"], "dofs": stored["dofs"], "library": spec["library"],
                     "outputs": values.tolist(), "setup_and_accuracy_s": startup, **gait_errors(values, reference)})
        e = rows[-1]
        print(f"{e['configuration']}: {e['tets']} tets, {e['dofs']} dofs, setup + accuracy {startup:.0f} s "
              f"(median step {1e3 * np.median(accuracy_times[key]) if accuracy_times[key] else float('nan'):.0f} ms): dy "
              f"{e['dy_percent']:.2f} % of the step, dth {e['dtheta_deg']:.3f} deg, tensions {e['tension_percent']:.2f} %; "
              "outputs " + "; ".join(" ".join(f"{x:.4f}" for x in v) for v in values), flush=True)
        del robot
    if steps:
        if DEFAULT not in robots:  # (the smoke run) times today's default too, for the ratio
            robots[DEFAULT] = make_robot(*DEFAULT, **warm)
        medians = timed_steps(robots, steps, spec["max_mm"])
    else:  # the cost of the accuracy steps themselves (the regression inputs, each from rest)
        if DEFAULT not in accuracy_times:
            accuracy_times[DEFAULT] = []
            gait_outputs(make_robot(*DEFAULT, **warm), inputs, accuracy_times[DEFAULT], increments)
        medians = {k: 1e3 * float(np.median(v)) if v else float("nan") for k, v in accuracy_times.items()}
    for r in rows:
        key = (r["order"], r["target_tets"])
        r["step_ms"] = medians[key]
        r["cost_ratio"] = medians[key] / medians[DEFAULT]
        r["worst_target_fraction"] = max(r[k] / TARGETS[k] for k in ("dy_percent", "dtheta_deg", "tension_percent"))
        r["meets_accuracy"] = r["worst_target_fraction"] <= 1.0
        r["meets_all"] = r["meets_accuracy"] and r["cost_ratio"] <= TARGETS["cost_ratio"]
    pareto(rows, "worst_target_fraction", "step_ms")
    return rows, ref_info, medians[DEFAULT]


def print_gait(rows, ref_info, default_ms, steps, library):
    robot = rows[0].get("robot", "inchworm")
    print(f"\n{robot} gait, {len(rows[0]['outputs'])} regression input(s), reference {ref_info['configuration']} "
          f"({ref_info['tets']} tets, {ref_info['dofs']} dofs, tolerance {ref_info.get('tolerance', REFERENCE_TOLERANCE):g}); {steps} timed steps per configuration "
          f"({'pulls from rest, releases warm' if library == 'rest' else f'warm start, {library}x{library} library' if library else 'cold: no warm start'}), "
          f"{platform.processor() or platform.machine()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'':1s} {'configuration':>16s} {'tets':>6s} {'dofs':>6s} {'dy err %':>9s} {'dth err deg':>11s} "
          f"{'T err %':>8s} {'ms/step':>8s} {'x default':>9s} {'targets':>8s}")
    for r in sorted(rows, key=lambda r: r["step_ms"]):
        verdict = "all" if r["meets_all"] else "accuracy" if r["meets_accuracy"] else "no"
        print(f"{'*' if r['pareto'] else ' '} {r['configuration']:>16s} {r['tets']:>6d} {r['dofs']:>6d} "
              f"{r['dy_percent']:>9.2f} {r['dtheta_deg']:>11.3f} {r['tension_percent']:>8.2f} {r['step_ms']:>8.1f} "
              f"{r['cost_ratio']:>9.2f} {verdict:>8s}")
    print(f"today's default ({label(*DEFAULT)}): {default_ms:.1f} ms per step in this run; targets: dy <= "
          f"{TARGETS['dy_percent']} % of the step, dtheta <= {TARGETS['dtheta_deg']} deg, tensions <= "
          f"{TARGETS['tension_percent']} %, cost <= {TARGETS['cost_ratio']:g} x the default")
    ok = [r for r in rows if r["meets_all"]]
    if ok:
        best = min(ok, key=lambda r: r["step_ms"])
        print(f"recommended default: {best['configuration']} ({best['step_ms']:.1f} ms per step, "
              f"{best['cost_ratio']:.2f} x today's; worst error {best['worst_target_fraction']:.2f} of its target)")
    else:
        accurate = [r for r in rows if r["meets_accuracy"]]
        best = min(accurate, key=lambda r: r["step_ms"]) if accurate else min(rows, key=lambda r: r["worst_target_fraction"])
        print(f"no configuration meets every target; closest: {best['configuration']} (worst error "
              f"{best['worst_target_fraction']:.2f} of its target, {best['cost_ratio']:.2f} x today's cost)")
    return best


def main(argv=None):
    ap = add_mode_arguments(argparse.ArgumentParser(description=__doc__.split("\n\n")[0]),
                            quick_help="3 cantilever meshes per order, 3 linear gait meshes against linear 6000, "
                                       "2 inputs, cold steps",
                            smoke_help="2 cantilever meshes per order, the coarsest linear gait mesh, one input")
    ap.add_argument("--part", choices=("cantilever", "gait", "all"), default="all", help="which study to run")
    ap.add_argument("--steps", type=int, default=None, help="timed gait steps per configuration "
                                                            "(default: smoke 1, quick 3, full 20; 0: the cost is "
                                                            "the median wall time of the accuracy steps)")
    ap.add_argument("--inputs", default=None, metavar="L1,L2;...",
                    help="gait inputs in mm instead of the five regression ones, e.g. '10,10;25,5'")
    ap.add_argument("--reference", type=int, default=None, metavar="TARGET",
                    help="shipped target size of a quadratic reference mesh (default: quick linear 6000, "
                         "full quadratic 6000)")
    ap.add_argument("--configs", default=None, metavar="ORDER:TARGET,...",
                    help="gait configurations instead of the mode's, e.g. '1:600,1:3000,2:600' (element order: "
                         "shipped target tets)")
    ap.add_argument("--continuation", type=int, default=1, metavar="N",
                    help="reach each accuracy pull from rest in N increments along the straight path (default 1: "
                         "one cold pull; the body has several equilibria at large asymmetric pulls)")
    ap.add_argument("--reference-cache", type=Path, default=None, metavar="PATH",
                    help="JSON file for the reference's outputs: read if it matches, else written")
    ap.add_argument("--outputs-cache", type=Path, default=None, metavar="DIR",
                    help="folder of each configuration's outputs: read where they are there (same inputs, robot "
                         "and continuation), else solved and written (several runs can then share the work)")
    ap.add_argument("--robot", choices=tuple(ROBOTS), default="inchworm",
                    help="the gait study's robot: without a floor (default), on the floor with fixed boxes "
                         "('floor') or with friction legs ('floor-friction'); the floor robots step cold and "
                         "their cost is that of the accuracy steps (--steps 0)")
    args = ap.parse_args(argv)
    mode = mode_of(args)
    contact_mode = ROBOTS[args.robot]
    steps = ({"smoke": 1, "quick": 3, "full": 20}[mode] if contact_mode is None else 0) if args.steps is None \
        else args.steps
    if steps < 0:
        ap.error(f"--steps must be >= 0 (0: the cost is the median of the accuracy steps), got {steps}")
    configs = None
    if args.configs:
        try:
            configs = [tuple(int(v) for v in c.split(":")) for c in args.configs.split(",")]
        except ValueError:
            configs = []
        if not configs or any(len(c) != 2 or c[0] not in (1, 2) for c in configs):
            ap.error(f"--configs must look like '1:600,2:2000' (order 1 or 2 : shipped target tets), got {args.configs!r}")
    if args.inputs:
        try:
            (GAIT if contact_mode is None else FLOOR_GAIT)[mode]["inputs"] = [tuple(float(v) for v in pair.split(",")) for pair in args.inputs.split(";")]
        except ValueError:
            ap.error(f"--inputs must look like '10,10;25,5' (mm), got {args.inputs!r}")
    spec = GAIT[mode] if contact_mode is None else FLOOR_GAIT[mode]
    payload = {"steps": steps, "targets": TARGETS, "inputs_mm": spec["inputs"], "robot": args.robot}
    rows = []
    if args.part in ("cantilever", "all"):
        cantilever_rows, summary = cantilever_study(mode)
        payload["cantilever"] = {"rows": cantilever_rows, **summary}
        rows += [{"study": "cantilever", **r} for r in cantilever_rows]
    if args.part in ("gait", "all"):
        if args.continuation < 1:
            ap.error(f"--continuation must be >= 1, got {args.continuation}")
        gait_rows, ref_info, default_ms = gait_study(mode, steps, args.reference, configs, args.reference_cache,
                                                     args.continuation, contact_mode, args.outputs_cache)
        best = print_gait(gait_rows, ref_info, default_ms, steps, spec["library"])
        payload["gait"] = {"rows": gait_rows, "reference": ref_info, "default_step_ms": default_ms,
                           "recommended": best["configuration"], "load_average": os.getloadavg()[0]}
        rows += [{"study": "gait", **r} for r in gait_rows]
    write_json(args.json, "bench_convergence", mode, rows, **payload)


if __name__ == "__main__":
    main()
