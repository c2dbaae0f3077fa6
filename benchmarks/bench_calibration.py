"""Calibration cost: time, Levenberg–Marquardt iterations, and the cost of one iteration against
a forward solve, for the shipped calibration setups (``softsim calibrate``).

    python benchmarks/bench_calibration.py [--smoke | --quick] [--json PATH]

Each row fits the setup's default parameters (finger: E; inchworm: the grid's and the ends'
moduli) to synthetic measurements of its bench experiment (6 or 8 tension pulls, 6 or 10 markers,
0.1 mm sensor noise, seed 0) from a start 33 % (finger) / 33 % and 100 % (inchworm) off. Columns:
``forward_s``, the mean time of one static solve of one actuation from rest (what a simulation
of the experiment costs per pull); ``sensitivity_s``, the mean time of the parameter
sensitivities of one actuation (:func:`softsim.sensitivity.equilibrium_kkt`: the last Newton
factorisation refined to the exact Hessian, or a fresh one; one multi-RHS solve); the fit's
wall time, its iterations and model evaluations; ``per_iteration_s`` and the same in units of a
forward simulation of the whole experiment (``iteration_vs_forward``: every pull from rest).
``--smoke``: the finger only; ``--quick``: the finger and the inchworm on its 600-tet mesh (2,076
tets); full: the finger and the inchworm's default mesh (3,344 tets), then the recovery table of
``docs/calibration.md`` (fits over 4 noise seeds at 0.1 mm and 10 at 0.5 mm: largest and RMS
error, mean reported standard deviation, how many 95 % intervals cover the truth; JSON key
``recovery``; about half an hour on a loaded 2-core machine).
"""
import argparse
import sys
import time

sys.path.insert(0, __import__("os").path.dirname(__file__))
from _common import add_mode_arguments, machine, mode_of, write_json  # noqa: E402

import numpy as np  # noqa: E402


def bench(name, setup, initial):
    from softsim.sensitivity import equilibrium_kkt, keep_last_factorization
    from softsim.calibration.fit import calibrate, synthesize
    from softsim.calibration.parameters import parse_parameter
    params = [parse_parameter(s, setup.region_groups) for s in setup.default_parameters]
    truth = np.array([p.value(setup.scene.body) for p in params])
    data = synthesize(setup, params, truth, noise_mm=0.1, seed=0)
    forward, sensitivity = [], []
    keep_last_factorization(setup.scene)     # as the fit's model does
    for i in range(len(data.actuations)):
        setup.reset()
        for actuator, method, value in data.actuation_settings(i):
            getattr(setup.actuators[actuator], method)(value)
        t0 = time.perf_counter()
        setup.scene.solve_static()
        forward.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        sens = equilibrium_kkt(setup.scene)
        sens.solve(np.column_stack([p.force_derivative(setup.scene.body) for p in params]))
        sensitivity.append(time.perf_counter() - t0)
    setup.reset()
    result = calibrate(setup, data, params, initial=initial, truth=truth)
    per_iteration = result.time / max(result.iterations, 1)
    return {"setup": name, "tets": setup.scene.body.n_tets, "parameters": ",".join(p.name for p in params),
            "actuations": len(data.actuations), "markers": len(data.markers),
            "forward_s": float(np.mean(forward)), "sensitivity_s": float(np.mean(sensitivity)),
            "fit_s": result.time, "iterations": result.iterations, "evaluations": result.evaluations,
            "newton_iterations": result.stats["newton_iterations"], "per_iteration_s": per_iteration,
            "iteration_vs_forward": per_iteration / float(np.sum(forward)),
            "max_error_percent": float(np.max(np.abs(100 * (result.values / truth - 1)))),
            "max_std_percent": float(np.max(100 * result.std / result.values))}


def recovery(name, setup, initial, noise_mm, seeds):
    """Rows of the recovery table: one per parameter, over ``seeds`` noise seeds."""
    from softsim.calibration.fit import calibrate, synthesize
    from softsim.calibration.parameters import parse_parameter
    params = [parse_parameter(s, setup.region_groups) for s in setup.default_parameters]
    truth = np.array([p.value(setup.scene.body) for p in params])
    errs, stds, cover, times = [], [], [], []
    for seed in seeds:
        r = calibrate(setup, synthesize(setup, params, truth, noise_mm=noise_mm, seed=seed), params, initial=initial,
                      truth=truth)
        errs.append(100 * (r.values / truth - 1))
        stds.append(100 * r.std / r.values)
        cover.append((r.interval95[:, 0] <= truth) & (truth <= r.interval95[:, 1]))
        times.append(r.time)
    errs, stds, cover = np.array(errs), np.array(stds), np.array(cover)
    return [{"setup": name, "tets": setup.scene.body.n_tets, "parameter": p.name, "truth": float(truth[k]),
             "noise_mm": noise_mm, "seeds": len(seeds), "max_abs_error_percent": float(np.abs(errs[:, k]).max()),
             "rms_error_percent": float(np.sqrt(np.mean(errs[:, k] ** 2))), "mean_std_percent": float(stds[:, k].mean()),
             "covered": int(cover[:, k].sum()), "median_fit_s": float(np.median(times))} for k, p in enumerate(params)]


def main(argv=None):
    parser = add_mode_arguments(argparse.ArgumentParser(description=__doc__.split("\n\n")[0]))
    args = parser.parse_args(argv)
    mode = mode_of(args)
    from softsim.apps.inchworm.calibration_setup import inchworm_setup
    from softsim.calibration.setups import finger_setup
    cases = [("finger", finger_setup, {}, [400e3])]
    if mode != "smoke":
        cases.append(("inchworm", inchworm_setup, {"target_tets": 600 if mode == "quick" else 3000}, [400e3, 300e3]))
    rows = []
    header = (f"{'setup':<9} {'tets':>5} {'pulls':>5} {'markers':>7} {'forward s':>9} {'sens s':>7} {'fit s':>7} "
              f"{'iter':>4} {'evals':>5} {'s/iter':>7} {'iter/fwd':>8} {'err %':>6} {'std %':>6}")
    print(header)
    for name, factory, options, initial in cases:
        row = bench(name, factory(**options), initial)
        rows.append(row)
        print(f"{row['setup']:<9} {row['tets']:>5} {row['actuations']:>5} {row['markers']:>7} {row['forward_s']:>9.3f} "
              f"{row['sensitivity_s']:>7.3f} {row['fit_s']:>7.2f} {row['iterations']:>4} {row['evaluations']:>5} "
              f"{row['per_iteration_s']:>7.2f} {row['iteration_vs_forward']:>8.2f} {row['max_error_percent']:>6.3f} "
              f"{row['max_std_percent']:>6.3f}", flush=True)
    table = []
    if mode == "full":
        print(f"\n{'setup':<9} {'parameter':<9} {'noise mm':>8} {'seeds':>5} {'max err %':>9} {'rms err %':>9} "
              f"{'mean std %':>10} {'covered':>7}")
        for name, factory, options, initial in cases:
            setup = factory(**options)
            for noise_mm, seeds in ((0.1, range(4)), (0.5, range(10))):
                for row in recovery(name, setup, initial, noise_mm, seeds):
                    table.append(row)
                    print(f"{row['setup']:<9} {row['parameter']:<9} {noise_mm:>8} {row['seeds']:>5} "
                          f"{row['max_abs_error_percent']:>9.3f} {row['rms_error_percent']:>9.3f} "
                          f"{row['mean_std_percent']:>10.3f} {row['covered']:>4}/{row['seeds']}", flush=True)
    info = machine()
    print(f"load average {info['load_average']:.2f} ({info['machine']})")
    write_json(args.json, "bench_calibration", mode, rows, recovery=table, **info)


if __name__ == "__main__":
    main()
