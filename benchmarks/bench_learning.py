"""Benchmark of deterministic learning (paper eqs 3, 4, 9) on the paper's workload.

Workload: N = 4913 RBF nodes (17^3 lattice, eta = 0.15), 8 trajectories x 4000 steps x 300
passes = 9.6 M updates of 3 state dimensions. The trajectories come from a toy inchworm-like
robot (dx = R(theta) g(l1, l2)) driven by seeded random inputs, normalised as in the paper.

Rows:

* ``dense reference``: the literal NumPy transcription of eqs 3-4 on dense S(Z)
  (:func:`learning.deterministic.train_trajectory_dense`) on a short trajectory;
* ``sparse numpy``: the same recursion step by step on sparse S(Z) in Python;
* ``taichi (short)``: the fast path on the same short trajectory (checks weights vs dense);
* ``taichi (workload)``: the fast path on the whole workload (``--quick``: 30 passes instead of
  300; ``--smoke``: 2 trajectories x 200 steps x 1 pass, a few seconds), split into the
  sparse-activation precompute and the compiled recursion;
* ``rls info-form (workload)``: the RLS identifier of :mod:`learning.recursive` on the same
  workload, one pass (its updates are the pairs), joint over the trajectories, including the
  N x N Cholesky solve; ``rls solve`` is that solve alone.

After the table: the error E (normalised, mean of the 3 states) of both on a held-out toy
trajectory, so cost and accuracy are side by side (the NLMS law after the benchmarked passes
against the RLS least-squares limit after one).

Threads: Taichi's CPU backend uses ``--threads`` threads (default: all cores); trajectories run
in parallel, one serial recursion each. NumPy/BLAS threads are left at their defaults.

Usage: ``python benchmarks/bench_learning.py [--smoke | --quick] [--json PATH] [--threads N]``
"""
import argparse
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from _common import add_mode_arguments, mode_of, write_json              # noqa: E402
from learning import _kernels                                         # noqa: E402
from learning.data import Trajectory, wrap_degrees                    # noqa: E402
from learning.deterministic import (DLSettings, train_trajectories,    # noqa: E402
                                    train_trajectory_dense)
from learning.normalization import fit_state_normalizer, paper_input_normalizer  # noqa: E402
from learning.rbf import RBFLattice                                   # noqa: E402


def toy_trajectory(n_steps, seed):
    """Toy inchworm: forward step and turn set by the cable pulls; seeded random inputs."""
    rng = np.random.default_rng(seed)
    U = rng.uniform(0.0, 30.0, (n_steps, 2))
    X = np.zeros((n_steps + 1, 3))
    for k, (l1, l2) in enumerate(U):
        th = np.deg2rad(X[k, 2])
        fwd, turn = 0.4 * (l1 + l2) + 0.01 * l1 * l2, 1.5 * (l1 - l2)
        X[k + 1] = X[k] + [np.cos(th) * fwd, np.sin(th) * fwd, turn]
        X[k + 1, 2] = wrap_degrees(X[k + 1, 2])
    return Trajectory(U, X, {"source": "toy", "seed": seed})


def normalised_pairs(trajs):
    zin, zst = paper_input_normalizer(), fit_state_normalizer(trajs)
    out = []
    for t in trajs:
        Z, dX = t.pairs()
        out.append((zin.transform(Z), zst.transform_increment(dX)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_mode_arguments(ap, quick_help="30 passes instead of 300, < 1 min",
                       smoke_help="2 trajectories x 200 steps x 1 pass, a few seconds")
    ap.add_argument("--threads", type=int, default=None, help="Taichi CPU threads (default: all)")
    ap.add_argument("--trajectories", type=int, default=None, help="default 8 (smoke: 2)")
    ap.add_argument("--steps", type=int, default=None, help="steps per trajectory, default 4000 (smoke: 200)")
    args = ap.parse_args(argv)
    mode = mode_of(args)
    smoke = mode == "smoke"
    args.trajectories = args.trajectories or (2 if smoke else 8)
    args.steps = args.steps or (200 if smoke else 4000)
    if args.trajectories < 1 or args.steps < 2:
        ap.error(f"--trajectories must be >= 1 and --steps >= 2, got {args.trajectories} and {args.steps}")

    passes = {"smoke": 1, "quick": 30, "full": 300}[mode]
    _kernels.taichi_ready(args.threads)
    from taichi.lang import impl
    threads = impl.current_cfg().cpu_max_num_threads
    lattice = RBFLattice()
    trajs = [toy_trajectory(args.steps, seed) for seed in range(args.trajectories)]
    pairs = normalised_pairs(trajs)
    rows = []

    # dense reference and the fast path on a short trajectory
    n_steps_short = 50 if smoke else 150
    Zs, dXs = pairs[0][0][:n_steps_short], pairs[0][1][:n_steps_short]
    short = DLSettings(passes=1 if smoke else 2)
    n_short = short.passes * len(Zs)
    t0 = time.perf_counter()
    W_dense = train_trajectory_dense(Zs, dXs, lattice, short)
    t_dense = time.perf_counter() - t0
    rows.append(("dense reference", n_short, t_dense, None))
    t0 = time.perf_counter()
    W_np = train_trajectories([(Zs, dXs)], lattice, short, backend="numpy")[0]
    t_np = time.perf_counter() - t0
    rows.append(("sparse numpy", n_short, t_np, float(np.abs(W_np - W_dense).max())))
    t0 = time.perf_counter()
    train_trajectories([(Zs, dXs)], lattice, DLSettings(passes=1))     # compile (or load cache)
    t_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    W_ti = train_trajectories([(Zs, dXs)], lattice, short)[0]
    t_ti_short = time.perf_counter() - t0
    diff_short = float(np.abs(W_ti - W_dense).max())
    rows.append(("taichi (short)", n_short, t_ti_short, diff_short))

    # the workload
    settings = DLSettings(passes=passes)
    n_updates = passes * sum(len(Z) for Z, _ in pairs)
    t0 = time.perf_counter()
    for Z, _ in pairs:
        lattice.sparse_csr(Z, settings.cutoff)
    t_csr = time.perf_counter() - t0
    load_before = os.getloadavg()[0]
    cpu0, t0 = time.process_time(), time.perf_counter()
    train_trajectories(pairs, lattice, settings)
    t_total = time.perf_counter() - t0
    cpu_total = time.process_time() - cpu0
    rows.append(("taichi (workload)", n_updates, t_total, None))

    from learning.combination import combine_weights, trajectory_excitation
    from learning.recursive import RecursiveLeastSquares
    t0 = time.perf_counter()
    rls = RecursiveLeastSquares(lattice, ridge=1e-3 * len(pairs), cutoff=settings.cutoff)
    for Z, dX in pairs:
        rls.update(Z, dX)
    t_acc = time.perf_counter() - t0
    t0 = time.perf_counter()
    W_rls = rls.weights()
    t_solve = time.perf_counter() - t0
    n_pairs = sum(len(Z) for Z, _ in pairs)
    rows.append(("rls info-form (workload)", n_pairs, t_acc + t_solve, None))
    rows.append(("rls solve", 1, t_solve, None))
    test_traj = toy_trajectory(args.steps // 4 or 50, 10_000)
    zin, zst = paper_input_normalizer(), fit_state_normalizer(trajs)
    Zt, dXt = test_traj.pairs()
    Zt, dXt = zin.transform(Zt), zst.transform_increment(dXt)
    wbars = train_trajectories(pairs, lattice, settings)
    W_dl = wbars[0] if len(wbars) == 1 else combine_weights(
        wbars, [trajectory_excitation(lattice, Z, settings.cutoff) for Z, _ in pairs], "max")
    err = {name: float(np.mean(np.sqrt(np.mean((lattice.evaluate(W, Zt, settings.cutoff) - dXt) ** 2, axis=0))))
           for name, W in (("dl", W_dl), ("rls", W_rls))}

    us_dense = t_dense / n_short * 1e6
    us_fast = t_total / n_updates * 1e6
    print(f"learning benchmark: N={lattice.n_nodes}, {args.trajectories} trajectories x "
          f"{args.steps} steps x {passes} passes; Taichi CPU threads={threads}; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    print(f"{'row':<20} {'updates':>10} {'wall s':>9} {'us/update':>10} {'max|dW| vs dense':>17}")
    for name, n, t, d in rows:
        print(f"{name:<20} {n:>10d} {t:>9.3f} {t / n * 1e6:>10.3f} {'' if d is None else f'{d:.2e}':>17}")
    # the sparse precompute is done once; only the recursion scales with the passes
    full_estimate = t_csr + max(t_total - t_csr, 0.0) * 300 / passes
    print(f"workload CPU time {cpu_total:.2f} s over {t_total:.2f} s wall "
          f"({cpu_total / t_total:.2f} cores busy); 1-min load average before it: {load_before:.2f} "
          "(other processes on the machine slow the wall time)")
    print(f"held-out E (normalised, mean of 3 states): DL after {passes} passes {err['dl']:.3g}, "
          f"RLS after 1 pass {err['rls']:.3g} (ratio DL / RLS {err['dl'] / err['rls']:.2f})")
    print(f"sparse-activation precompute (all trajectories): {t_csr:.3f} s; kernel compile/cache "
          f"load: {t_compile:.2f} s")
    if smoke:
        print("smoke run: sizes too small for a speed-up or an extrapolation to the paper's workload")
    else:
        print(f"speed-up over dense: {us_dense / us_fast:.0f}x; full workload (300 passes) "
              f"{'measured' if mode == 'full' else 'extrapolated'}: {full_estimate:.1f} s "
              f"(dense would take {us_dense * 1e-6 * 300 * args.trajectories * args.steps / 60:.0f} min); "
              f"weights vs dense: max|dW| = {diff_short:.1e} (max|W| = {np.abs(W_dense).max():.2f})")
    result = {
        "nodes": lattice.n_nodes, "trajectories": args.trajectories, "steps": args.steps,
        "passes": passes, "threads": threads, "updates": n_updates,
        "workload_wall_s": t_total, "workload_cpu_s": cpu_total, "load_average_before": load_before, "us_per_update": us_fast, "dense_us_per_update": us_dense,
        "numpy_sparse_us_per_update": t_np / n_short * 1e6, "speedup_vs_dense": us_dense / us_fast,
        "csr_precompute_s": t_csr, "compile_s": t_compile, "max_abs_weight_diff_vs_dense": diff_short,
        "max_abs_weight_dense": float(np.abs(W_dense).max()), "full_workload_s_estimate": full_estimate,
        "quick": args.quick, "rls_wall_s": t_acc + t_solve, "rls_solve_s": t_solve,
        "heldout_error_dl": err["dl"], "heldout_error_rls": err["rls"],
    }
    write_json(args.json, "bench_learning", mode,
               [{"row": name, "updates": n, "wall_s": t, "us_per_update": t / n * 1e6, "max_abs_dw_vs_dense": d}
                for name, n, t, d in rows], **result)
    return result


if __name__ == "__main__":
    main()
