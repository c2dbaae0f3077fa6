"""Benchmark of the inchworm gait step (quasi-static).

Reports, for each configuration measured side by side in one run: the median wall time of one
gait step over random inputs (l1, l2 uniform in [0, 30] mm), its split by phase, the Newton
iterations per phase, and the start-up cost (mesh + warm-start library). Then the error of the
default (quick) setting against a refined reference (finer mesh, tighter tolerance) on
(Δy1, Δy2, Δθ) for a few inputs.

    python benchmarks/bench_gait.py [--smoke | --quick] [--json PATH] [--steps N]

``--quick``: 15 steps, two configurations, a 6k-tet reference (< 1 min on an idle machine);
``--smoke``: the default configuration only, 2 steps, and the increments of one input without
the refined reference (proves the script runs in a few seconds; the numbers then mean little).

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
from softsim.units import MM

DEFAULT = "default (3k tets, shifted Hessian)"


def measure(params, steps, seed=0):
    t0 = time.perf_counter()
    robot = Inchworm(params)
    robot.step(15 * MM, 15 * MM)  # builds the warm-start library, compiles kernels
    startup = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    times, phases = [], {}
    for _ in range(steps):
        r = robot.step(*rng.uniform(0, 30 * MM, 2))
        times.append(r.info["time"])
        for name, ph in r.info["phases"].items():
            phases.setdefault(name, {"time": [], "iterations": []})
            phases[name]["time"].append(ph["time"])
            phases[name]["iterations"].append(ph["iterations"])
    return {"tets": robot.mesh.n_tets, "startup_s": startup, "median_step_ms": 1e3 * float(np.median(times)),
            "p90_step_ms": 1e3 * float(np.percentile(times, 90)),
            "phases": {k: {"median_ms": 1e3 * float(np.median(v["time"])),
                           "mean_iterations": float(np.mean(v["iterations"]))} for k, v in phases.items()}}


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
    configs = {DEFAULT: InchwormParams(),
               "projected Hessian": InchwormParams(hessian="auto"),
               "no warm start": InchwormParams(warm_start=False)}
    if mode != "full":
        configs.pop("no warm start")
    if mode == "smoke":
        configs.pop("projected Hessian")
    results = {name: measure(p, steps) for name, p in configs.items()}

    print(f"gait step, {steps} random steps per configuration, {platform.processor() or platform.machine()}, "
          f"threads {threads}")
    print(f"{'configuration':38s} {'tets':>5s} {'median ms':>10s} {'p90 ms':>8s} {'pull ms':>8s} {'pull it':>8s} "
          f"{'release ms':>10s} {'release it':>10s} {'startup s':>9s}")
    for name, r in results.items():
        ph = r["phases"]
        print(f"{name:38s} {r['tets']:5d} {r['median_step_ms']:10.1f} {r['p90_step_ms']:8.1f} "
              f"{ph['pull']['median_ms']:8.1f} {ph['pull']['mean_iterations']:8.2f} "
              f"{ph['release']['median_ms']:10.1f} {ph['release']['mean_iterations']:10.2f} {r['startup_s']:9.1f}")
    base = results[DEFAULT]["median_step_ms"]
    for name, r in results.items():
        print(f"  ratio {name} / default: {r['median_step_ms'] / base:.2f}")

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
