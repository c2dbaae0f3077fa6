"""Quasi-static cantilever: time to equilibrium (relative residual 1e-8), time per Newton
iteration split into assembly / factorisation / solve, scaling exponent, peak memory, and a
PARDISO mtype 2 (SPD Cholesky) vs −2 (Bunch–Kaufman) factorisation comparison.

    python benchmarks/bench_static.py [--smoke | --quick] [--json PATH] [--solvers pardiso,splu,cg]
                                      [--mkl-threads N] [--taichi-threads N] [--blas-threads N]

Scene: 0.1 × 0.01 × 0.01 m beam, E = 5 MPa, ν = 0.3, ρ = 1100 kg/m³, clamped at x = 0, gravity;
stable neo-Hookean; tip sag ≈ 3 % of the length (3 Newton iterations from rest). Meshes of
6·nx·ny·nz tets: 2k, 10k, 50k, 100k (``--quick``: 2k, 10k; ``--smoke``: 288 tets, PARDISO only,
one repeat, a few seconds). "cold" is the first solve of a
fresh scene (pattern build and PARDISO symbolic analysis included, Taichi kernels already
compiled by a warm-up solve), "warm" a repeated solve from rest with the same solver.
"""
import sys

sys.path.insert(0, __import__("os").path.dirname(__file__))
from _common import add_mode_arguments, mode_of, write_json  # noqa: E402
from _fem_common import add_thread_arguments, apply_thread_settings  # noqa: E402

THREADS = apply_thread_settings()

import argparse  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from _fem_common import PhaseTimer, cantilever_scene, load_average  # noqa: E402

SIZES = {"smoke": (12, 2, 2), "2k": (24, 4, 4), "10k": (46, 6, 6), "50k": (84, 10, 10), "100k": (116, 12, 12)}


def peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def bench_size(cells, solver_name, repeats=2):
    scene = cantilever_scene(cells, linear_solver=solver_name)
    timer = PhaseTimer()
    timer.install(scene.static_solver.newton)
    rest = scene.body.positions
    t0 = time.perf_counter()
    r = scene.solve_static()
    cold = time.perf_counter() - t0
    warm = []
    phases = None
    linear = scene.static_solver.newton.linear
    for _ in range(repeats):
        scene.body.positions = rest
        timer.reset()
        cg_before = getattr(linear, "total_iterations", 0)
        t0 = time.perf_counter()
        r = scene.solve_static()
        warm.append(time.perf_counter() - t0)
        if warm[-1] == min(warm):  # phases of the fastest repeat
            phases = {k: v / max(r.iterations, 1) for k, v in timer.t.items()}
            cg_its = getattr(linear, "total_iterations", 0) - cg_before
    assert r.converged and r.residual <= 1e-8
    return dict(tets=scene.body.n_tets, dofs=scene.body.n_dofs, solver=solver_name, iterations=r.iterations,
                residual=r.residual, cold_s=cold, warm_s=min(warm), per_iteration_s=min(warm) / r.iterations,
                **{f"{k}_ms_per_it": 1e3 * v for k, v in phases.items()}, peak_rss_mb=peak_rss_mb(),
                cg_iterations_per_newton=cg_its / max(r.iterations, 1) if solver_name == "cg" else None)


def mtype_comparison(cells, repeats=5):
    """Factorisation (phase 22) times of the first Newton matrix with PARDISO mtype 2 and −2."""
    from pypardiso.pardiso_wrapper import PyPardisoSolver
    scene = cantilever_scene(cells)
    from softsim.solver.assembly import StiffnessAssembler
    body = scene.body
    assembler = StiffnessAssembler(body)
    free = np.ones(body.n_dofs, bool)
    free[(3 * scene.clamp.vertices[:, None] + np.arange(3)).ravel()] = False
    pattern = assembler.reduced(free)
    body.compute_element_hessians()
    K = pattern.matrix(assembler.element_data())
    out = {}
    b = np.ones((K.shape[0], 1))
    for mtype in (2, -2):
        s = PyPardisoSolver(mtype=mtype)
        if mtype == -2:
            s.set_iparm(1, 1)
            s.set_iparm(2, 2)
            s.set_iparm(10, 8)
            s.set_iparm(21, 1)
        s._check_A(K)
        s.set_phase(11)
        t0 = time.perf_counter()
        s._call_pardiso(K, b)
        analysis = time.perf_counter() - t0
        times, solves = [], []
        for _ in range(repeats):
            s.set_phase(22)
            t0 = time.perf_counter()
            s._call_pardiso(K, b)
            times.append(time.perf_counter() - t0)
            s.set_phase(33)
            t0 = time.perf_counter()
            s._call_pardiso(K, b)
            solves.append(time.perf_counter() - t0)
        s.free_memory(everything=True)
        out[mtype] = dict(analysis_ms=1e3 * analysis, factor_ms=1e3 * float(np.median(times)),
                          solve_ms=1e3 * float(np.median(solves)))
    return dict(tets=body.n_tets, mtype2=out[2], mtype_minus2=out[-2])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_mode_arguments(parser, quick_help="2k and 10k tets only, < 1 min",
                       smoke_help="288 tets, PARDISO, one repeat, a few seconds")
    parser.add_argument("--solvers", default=None, help="comma list of pardiso, splu, cg (default: all at <= 10k "
                                                        "tets, pardiso above)")
    parser.add_argument("--sizes", default=None, help="comma list of 2k,10k,50k,100k")
    add_thread_arguments(parser)
    args = parser.parse_args()
    mode = mode_of(args)
    import softsim
    softsim.init(num_threads=THREADS["taichi_cpu_max_num_threads"])
    default_sizes = {"smoke": ["smoke"], "quick": ["2k", "10k"], "full": ["2k", "10k", "50k", "100k"]}[mode]
    sizes = args.sizes.split(",") if args.sizes else default_sizes
    unknown = sorted(set(sizes) - set(SIZES))
    if unknown:
        parser.error(f"unknown --sizes {', '.join(unknown)}; choose from {', '.join(SIZES)}")
    print(f"threads: {THREADS}, load average at start {load_average():.2f}")
    t0 = time.perf_counter()
    if mode != "smoke":
        bench_size((6, 1, 1), "pardiso", repeats=1)          # compile the Taichi kernels
        if not args.solvers or "cg" in args.solvers:
            bench_size((6, 1, 1), "cg", repeats=1)
        print(f"warm-up (Taichi kernel compile / cache load): {time.perf_counter() - t0:.1f} s")
    rows = []
    for size in sizes:
        solvers = args.solvers.split(",") if args.solvers else (
            ["pardiso"] if mode == "smoke" or size not in ("2k", "10k") else ["pardiso", "splu", "cg"])
        for s in solvers:
            row = bench_size(SIZES[size], s, repeats=1 if mode == "smoke" else 2)
            rows.append(row)
            print(f"  {row['tets']:>7} tets {s:8s}: warm {row['warm_s']:.3f} s ({row['iterations']} it), cold "
                  f"{row['cold_s']:.3f} s", flush=True)
    header = (f"{'tets':>7} {'dofs':>7} {'solver':8} {'iters':>5} {'cold s':>8} {'warm s':>8} {'ms/iter':>8} "
              f"{'assembly':>9} {'factor':>8} {'solve':>7} {'eval':>7} {'peak MB':>8} {'CG it/Newton':>12}")
    print("\nquasi-static cantilever to relative residual 1e-8 (times per Newton iteration in ms)")
    print(header)
    for r in rows:
        print(f"{r['tets']:>7} {r['dofs']:>7} {r['solver']:8} {r['iterations']:>5} {r['cold_s']:>8.3f} "
              f"{r['warm_s']:>8.3f} {1e3 * r['per_iteration_s']:>8.1f} {r['assembly_ms_per_it']:>9.1f} "
              f"{r['factorization_ms_per_it']:>8.1f} {r['solve_ms_per_it']:>7.1f} {r['evaluation_ms_per_it']:>7.1f} "
              f"{r['peak_rss_mb']:>8.0f} {r['cg_iterations_per_newton'] or '':>12}")
    pard = [r for r in rows if r["solver"] == "pardiso"]
    summary = {}
    if len(pard) >= 2:
        n = np.log([r["tets"] for r in pard])
        exponent = float(np.polyfit(n, np.log([r["per_iteration_s"] for r in pard]), 1)[0])
        exp_asm = float(np.polyfit(n, np.log([r["assembly_ms_per_it"] for r in pard]), 1)[0])
        print(f"fitted scaling exponent of time per Newton iteration (pardiso, {pard[0]['tets']}..{pard[-1]['tets']} "
              f"tets): {exponent:.2f}  (assembly alone: {exp_asm:.2f})")
        summary.update(scaling_exponent=exponent, assembly_scaling_exponent=exp_asm)
    mt = [mtype_comparison(SIZES[s], repeats=1 if mode == "smoke" else 5) for s in sizes[:4]]
    print("\nPARDISO factorisation of the first Newton matrix, mtype 2 (Cholesky) vs -2 (Bunch-Kaufman), ms")
    print(f"{'tets':>7} {'analysis 2':>11} {'factor 2':>9} {'solve 2':>8} {'analysis -2':>12} {'factor -2':>10} "
          f"{'solve -2':>9}")
    for m in mt:
        a, b = m["mtype2"], m["mtype_minus2"]
        print(f"{m['tets']:>7} {a['analysis_ms']:>11.1f} {a['factor_ms']:>9.1f} {a['solve_ms']:>8.1f} "
              f"{b['analysis_ms']:>12.1f} {b['factor_ms']:>10.1f} {b['solve_ms']:>9.1f}")
    summary["pardiso_mtype"] = mt
    print(f"peak resident memory {peak_rss_mb():.0f} MB; load average at end {load_average():.2f}")
    summary["peak_rss_mb"] = peak_rss_mb()
    write_json(args.json, "bench_static", mode, rows, threads=THREADS, **summary)


if __name__ == "__main__":
    main()
