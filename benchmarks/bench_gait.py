"""Benchmark of the inchworm gait step (quasi-static).

Reports, for each configuration measured side by side in one run (the robots stepped in turn on
the same inputs, so machine load hits all alike): the median wall time of one gait step over
random inputs (l1, l2 uniform in [0, 30] mm), its split by phase, the Newton iterations per
phase (a floor phase's lagged friction re-solves included; ``lag``: solves per pull), and the
start-up cost (mesh + warm-start library). The floor robot on the same mesh (fixed boxes, and
friction legs; gravity, IPC contact, friction, warm-started from its shipped library) is measured
beside the no-floor robot, with its ratio to it (also on the same inputs: the floor robots may
take only the first few of them, ``ratio_same_inputs``). Then the error of the default (quick) setting
against a refined reference (finer mesh, tighter tolerance) on (Δy1, Δy2, Δθ) for a few inputs.

    python benchmarks/bench_gait.py [--smoke | --quick] [--json PATH] [--steps N]

``--quick``: 15 steps (the floor robots 5), four configurations, a 6k-tet reference (about 1 min
on an idle machine); ``--smoke``: the default configuration only, 2 steps, and the increments of
one input without the refined reference (proves the script runs in a few seconds; the numbers
then mean little).

Thread settings: Taichi uses all cores (2 here) for its kernels; PARDISO runs on
``$SOFTSIM_MKL_THREADS`` threads (default 1). Both are printed with the results.
"""
import argparse
import os
import platform
import time

import numpy as np

from _common import add_mode_arguments, mode_of, write_json
from softsim.apps.inchworm import Inchworm, InchwormParams
from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
from softsim.errors import ActuationError
from softsim.units import MM

DEFAULT = "default (3k tets, shifted Hessian)"
FIXED_FLOOR = "fixed boxes + floor (warm start)"
FRICTION_FLOOR = "friction legs + floor (warm start)"


def measure(makers, steps, seed=0, floor_steps=None):
    """Each robot of ``makers`` ({name: factory}) built and warmed up (one step: kernels, warm-start
    library), then stepped on the same ``steps`` random inputs in turn (the floor robots on the
    first ``floor_steps`` of them)."""
    robots, startup = {}, {}
    for name, make in makers.items():
        t0 = time.perf_counter()
        robots[name] = make()
        robots[name].step(15 * MM, 15 * MM)  # builds (or loads) the warm-start library, compiles kernels
        startup[name] = time.perf_counter() - t0
    inputs = np.random.default_rng(seed).uniform(0, 30 * MM, (steps, 2))
    log = {name: {"times": [], "inputs": [], "phases": {}, "failed": 0} for name in robots}
    for k, (l1, l2) in enumerate(inputs):
        for name, robot in robots.items():     # interleaved
            if isinstance(robot, FloorInchworm) and floor_steps is not None and k >= floor_steps:
                continue
            try:
                r = robot.step(l1, l2)
            except ActuationError as exc:      # reported, not hidden
                log[name]["failed"] += 1
                print(f"{name}: ({l1 / MM:.1f}, {l2 / MM:.1f}) mm failed: {str(exc)[:160]}")
                continue
            log[name]["times"].append(r.info["time"])
            log[name]["inputs"].append(k)
            for phase, ph in r.info["phases"].items():
                rec = log[name]["phases"].setdefault(phase, {"time": [], "iterations": [], "lagged": [], "failed": []})
                rec["time"].append(ph["time"])
                rec["iterations"].append(ph["iterations"])
                rec["lagged"].append(ph.get("lagged_iterations", 1))
                rec["failed"].append(bool(ph.get("lag_failed", False)))
    out = {}
    for name, robot in robots.items():
        times, phases = log[name]["times"], log[name]["phases"]
        out[name] = {"tets": robot.mesh.n_tets, "steps": len(times), "failed": log[name]["failed"],
                     "inputs": list(log[name]["inputs"]), "step_ms": [1e3 * t for t in times],
                     "startup_s": startup[name],
                     "median_step_ms": 1e3 * float(np.median(times)),
                     "p90_step_ms": 1e3 * float(np.percentile(times, 90)),
                     "phases": {k: {"median_ms": 1e3 * float(np.median(v["time"])),
                                    "mean_iterations": float(np.mean(v["iterations"])),
                                    "mean_solves": float(np.mean(v["lagged"])),
                                    "dropped_relags": int(np.sum(v["failed"]))} for k, v in phases.items()}}
    return out


def deltas(params, inputs_mm):
    robot = Inchworm(params)
    out = []
    for l1, l2 in inputs_mm:
        robot.reset()
        s0 = robot.state()
        s1 = robot.step(l1 * MM, l2 * MM).state
        out.append([(s1[0] - s0[0]) / MM, (s1[1] - s0[1]) / MM, np.degrees(s1[2] - s0[2])])
    return np.array(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_mode_arguments(ap, quick_help="fewer steps, coarser reference, < 1 min",
                       smoke_help="default configuration, 2 steps, one accuracy input")
    ap.add_argument("--steps", type=int, default=None, help="random steps per configuration (default 100; "
                                                            "quick 15, smoke 2)")
    args = ap.parse_args()
    mode = mode_of(args)
    steps = args.steps or {"smoke": 2, "quick": 15, "full": 100}[mode]
    if steps < 1:
        ap.error(f"--steps must be at least 1, got {steps}")
    threads = {"taichi_cpu_threads": os.cpu_count(), "mkl_threads": int(os.environ.get("SOFTSIM_MKL_THREADS", "1"))}
    configs = {DEFAULT: lambda: Inchworm(InchwormParams()),
               "projected Hessian": lambda: Inchworm(InchwormParams(hessian="auto")),
               "no warm start": lambda: Inchworm(InchwormParams(warm_start=False)),
               FIXED_FLOOR: lambda: FloorInchworm(InchwormParams(), FloorParams(contact_mode="fixed-box",
                                                                                warm_start=True)),
               FRICTION_FLOOR: lambda: FloorInchworm(InchwormParams(), FloorParams(contact_mode="friction",
                                                                                   warm_start=True))}
    if mode != "full":
        configs.pop("no warm start")
    if mode == "smoke":
        for name in ("projected Hessian", FIXED_FLOOR, FRICTION_FLOOR):
            configs.pop(name)
    results = measure(configs, steps, floor_steps=5 if mode == "quick" else None)

    print(f"gait step, {steps} random steps per configuration (floor robots: the first {min(steps, 5) if mode == 'quick' else steps}), "
          f"interleaved, {platform.processor() or platform.machine()}, threads {threads}, load average "
          f"{os.getloadavg()[0]:.1f}")
    print("Newton iterations per phase (mean; a floor pull's lagged friction re-solves included, 'lag': solves "
          "per pull, 'drop': pulls whose re-lagged solve failed and was dropped: its iterations are in the pull's "
          "time, not in its count)")
    print(f"{'configuration':38s} {'tets':>5s} {'median ms':>10s} {'p90 ms':>8s} {'ratio':>6s} {'fix it':>6s} "
          f"{'pull ms':>8s} {'pull it':>8s} {'lag':>4s} {'drop':>4s} {'switch it':>9s} {'release ms':>10s} {'release it':>10s} "
          f"{'startup s':>9s}")
    base = results[DEFAULT]["median_step_ms"]

    def same_input_ratio(r):
        """The median step of ``r`` over the median step of the default on the same inputs."""
        default = dict(zip(results[DEFAULT]["inputs"], results[DEFAULT]["step_ms"]))
        shared = [k for k in r["inputs"] if k in default]
        return float(np.median(r["step_ms"])) / float(np.median([default[k] for k in shared])) if shared \
            else float("nan")

    for r in results.values():
        r["ratio_same_inputs"] = same_input_ratio(r)
    for name, r in results.items():
        ph = r["phases"]
        print(f"{name:38s} {r['tets']:5d} {r['median_step_ms']:10.1f} {r['p90_step_ms']:8.1f} "
              f"{r['median_step_ms'] / base:6.2f} {ph.get('fix_front', {}).get('mean_iterations', 0.0):6.2f} "
              f"{ph['pull']['median_ms']:8.1f} {ph['pull']['mean_iterations']:8.2f} {ph['pull']['mean_solves']:4.1f} {ph['pull']['dropped_relags']:4d} "
              f"{ph['switch']['mean_iterations']:9.2f} {ph['release']['median_ms']:10.1f} "
              f"{ph['release']['mean_iterations']:10.2f} {r['startup_s']:9.1f}")
    for name, r in results.items():
        print(f"  ratio {name} / default: {r['median_step_ms'] / base:.2f}; on the same inputs "
              f"({r['steps']} steps, medians): {r['ratio_same_inputs']:.2f}")

    if mode == "smoke":
        inputs = [(10, 10)]
        quick = deltas(InchwormParams(), inputs)
        print(f"\nsmoke run: increments at {inputs[0]} mm (dy1, dy2 mm, dtheta deg) {np.round(quick[0], 3).tolist()}; "
              f"no refined reference")
        write_json(args.json, "bench_gait", mode, [{"configuration": name, **r} for name, r in results.items()],
                   steps=steps, threads=threads, configurations=results,
                   accuracy={"inputs_mm": inputs, "quick": quick.tolist(), "reference": None, "reference_tets": None})
        return
    inputs = [(10, 10), (30, 30), (25, 5), (5, 25), (18, 27)]
    ref_params = InchwormParams(target_tets=6000 if mode == "quick" else 20000, tolerance=1e-9, warm_start_grid=4)
    quick = deltas(InchwormParams(), inputs)
    ref = deltas(ref_params, inputs)
    err = quick - ref
    print(f"\nquick setting ({InchwormParams().target_tets} target tets, tol 1e-6) vs reference "
          f"({ref_params.target_tets} target tets, tol 1e-9):")
    print(f"{'l1,l2 mm':>10s} {'dy1 mm':>8s} {'ref':>8s} {'dy2 mm':>8s} {'ref':>8s} {'dth deg':>8s} {'ref':>8s}")
    for (l1, l2), q, r in zip(inputs, quick, ref):
        print(f"{l1:4.0f},{l2:4.0f}  {q[0]:8.3f} {r[0]:8.3f} {q[1]:8.3f} {r[1]:8.3f} {q[2]:8.3f} {r[2]:8.3f}")
    print(f"max |error|: dy {np.abs(err[:, :2]).max():.3f} mm, dtheta {np.abs(err[:, 2]).max():.3f} deg")
    write_json(args.json, "bench_gait", mode, [{"configuration": name, **r} for name, r in results.items()],
               steps=steps, threads=threads, configurations=results,
               accuracy={"inputs_mm": inputs, "quick": quick.tolist(), "reference": ref.tolist(),
                         "reference_tets": ref_params.target_tets})


if __name__ == "__main__":
    main()
