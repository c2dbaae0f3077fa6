"""Benchmark of contact: the inchworm gait step on a floor (IPC barrier + friction, optionally
self-contact in the lattice) against the fixed-box step without a floor, on the same mesh, the
robots stepped in turn on the same random inputs (interleaved, so machine load hits all alike).

    python benchmarks/bench_contact.py [--smoke | --quick] [--json PATH] [--steps N]

Per configuration: median and p90 wall time of a gait step, the ratio to the warm fixed-box step
without a floor (issue 26's targets: the fixed boxes on the floor ≤ 1.5×, the friction legs
≤ 3×, with self-contact ≤ 5×, all warm-started), Newton iterations per phase (mean; a pull's
lagged friction re-solves included, ``lag``: solves per pull; ``drop``: pulls whose re-lagged solve
failed and was dropped, its iterations not counted), contact pairs within d̂ at the end
of a step (``pairs``), self-contact broad-phase candidates, CCD calls and CCD time per step.
Full run: the shipped 3,344-tet robot, 6 steps (about 15 min on the loaded 2-core machine);
``--quick``: the 600-tet robot, 2 steps; ``--smoke``: 600 tets, 1 step, the baseline (no warm-start
library) and the friction legs only (proves the script runs).
Inputs: l1, l2 uniform in [0, 25] mm (seed 0). The "(warm start)" floor configurations start each
phase from the floor library of :class:`~softsim.apps.inchworm.floor.FloorParams` ``warm_start``
(25 cold steps to build on first use, then cached on disk: the start-up column shows which).
"""
import argparse
import os
import time

import numpy as np

from _common import add_mode_arguments, mode_of, write_json
from softsim.apps.inchworm import Inchworm, InchwormParams
from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
from softsim.units import MM

BASELINE = "fixed boxes, no floor (warm start)"


def configurations(tets, self_contact=True, warm_start=True):
    params = InchwormParams(target_tets=tets)
    configs = {BASELINE: lambda: Inchworm(params.replace(warm_start=warm_start)),
               "fixed boxes, no floor (cold start)": lambda: Inchworm(params.replace(warm_start=False)),
               "fixed boxes + floor": lambda: FloorInchworm(params, FloorParams(contact_mode="fixed-box")),
               "friction legs + floor": lambda: FloorInchworm(params, FloorParams(contact_mode="friction")),
               "fixed boxes + floor (warm start)": lambda: FloorInchworm(
                   params, FloorParams(contact_mode="fixed-box", warm_start=True)),
               "friction legs + floor (warm start)": lambda: FloorInchworm(
                   params, FloorParams(contact_mode="friction", warm_start=True))}
    if self_contact:
        configs["friction legs + floor + self-contact"] = lambda: FloorInchworm(
            params, FloorParams(contact_mode="friction", self_contact=True))
    return configs


def main(argv=None):
    parser = add_mode_arguments(argparse.ArgumentParser(description=__doc__.split("\n")[0]))
    parser.add_argument("--steps", type=int, help="gait steps per configuration")
    args = parser.parse_args(argv)
    mode = mode_of(args)
    tets = 3000 if mode == "full" else 600
    steps = args.steps or {"smoke": 1, "quick": 2, "full": 6}[mode]
    t0 = time.perf_counter()
    robots = {}
    configs = configurations(tets, self_contact=mode != "smoke", warm_start=mode != "smoke")
    if mode == "smoke":            # the baseline and one floor mode, no warm-up step
        configs = {k: v for k, v in configs.items() if k in (BASELINE, "friction legs + floor")}
    for name, make in configs.items():
        t = time.perf_counter()
        robots[name] = make()
        if mode != "smoke":
            robots[name].step(10 * MM, 10 * MM)      # kernels compiled, libraries built
        robots[name].startup = time.perf_counter() - t
    inputs = np.random.default_rng(0).uniform(0.0, 25.0 * MM, (steps, 2))
    log = {name: {"time": [], "phases": {}, "ccd_time": [], "ccd_calls": [], "collisions": [], "candidates": [],
                  "failed": 0} for name in robots}
    for l1, l2 in inputs:
        for name, robot in robots.items():      # interleaved
            contact = getattr(robot, "contact", None)
            before = dict(contact.stats) if contact is not None else None
            robot.reset()
            try:
                r = robot.step(l1, l2)
            except Exception as exc:            # reported, not hidden
                log[name]["failed"] += 1
                print(f"{name}: ({l1 / MM:.1f}, {l2 / MM:.1f}) mm failed: {str(exc)[:160]}")
                continue
            entry = log[name]
            entry["time"].append(r.info["time"])
            for phase, ph in r.info["phases"].items():
                entry["phases"].setdefault(phase, []).append(ph["iterations"])
            entry.setdefault("lag", []).append(r.info["phases"]["pull"].get("lagged_iterations", 1))
            entry.setdefault("drop", []).append(bool(r.info["phases"]["pull"].get("lag_failed", False)))
            if contact is not None:
                s = contact.stats
                entry["ccd_time"].append(s["ccd_time"] - before["ccd_time"])
                entry["ccd_calls"].append(s["ccd_calls"] - before["ccd_calls"])
                entry["collisions"].append(s["collisions"])
                entry["candidates"].append(s["candidates"])
    base = float(np.median(log[BASELINE]["time"])) if log[BASELINE]["time"] else float("nan")
    rows = []
    for name, entry in log.items():
        med = float(np.median(entry["time"])) if entry["time"] else float("nan")
        row = {"configuration": name, "tets": robots[name].mesh.n_tets, "steps": len(entry["time"]),
               "failed": entry["failed"], "median_step_ms": 1e3 * med,
               "p90_step_ms": 1e3 * float(np.percentile(entry["time"], 90)) if entry["time"] else float("nan"),
               "ratio_to_fixed_box": med / base, "startup_s": robots[name].startup}
        for phase, its in entry["phases"].items():
            row[f"iterations_{phase}"] = float(np.mean(its))
        if entry.get("lag"):
            row["pull_solves"] = float(np.mean(entry["lag"]))
            row["dropped_relags"] = int(np.sum(entry["drop"]))
        if entry["ccd_calls"]:
            row.update({"ccd_calls_per_step": float(np.mean(entry["ccd_calls"])),
                        "ccd_ms_per_step": 1e3 * float(np.mean(entry["ccd_time"])),
                        "pairs_within_dhat": float(np.mean(entry["collisions"])),
                        "self_candidates": float(np.mean(entry["candidates"]))})
        rows.append(row)
    print(f"inchworm gait step with floor contact ({mode}, {steps} steps, interleaved; load average "
          f"{os.getloadavg()[0]:.1f}; total {time.perf_counter() - t0:.0f} s)")
    print("Newton iterations per phase (mean; a phase's lagged friction iterations included; 'drop': pulls whose "
          "re-lagged solve failed and was dropped); start-up: "
          "robot, kernels, the warm-start library (loaded, or built once and cached)")
    head = f"{'configuration':42s} {'ms/step':>9s} {'ratio':>6s} {'fix':>4s} {'pull':>5s} {'lag':>4s} {'switch':>6s} " \
           f"{'release':>7s} {'drop':>4s} {'CCD ms':>7s} {'pairs':>6s} {'cand.':>6s} {'start s':>7s} {'fail':>4s}"
    print(head)
    for r in rows:
        print(f"{r['configuration']:42s} {r['median_step_ms']:9.0f} {r['ratio_to_fixed_box']:6.2f} "
              f"{r.get('iterations_fix_front', 0):4.1f} {r.get('iterations_pull', 0):5.1f} {r.get('pull_solves', 1):4.1f} "
              f"{r.get('iterations_switch', 0):6.1f} {r.get('iterations_release', 0):7.1f} {r.get('dropped_relags', 0):4d} "
              f"{r.get('ccd_ms_per_step', 0):7.1f} {r.get('pairs_within_dhat', 0):6.0f} "
              f"{r.get('self_candidates', 0):6.0f} {r['startup_s']:7.1f} {r['failed']:4d}")
    write_json(args.json, "bench_contact", mode, rows, inputs_mm=(inputs / MM).tolist(),
               load_average=os.getloadavg()[0])
    return rows


if __name__ == "__main__":
    main()
