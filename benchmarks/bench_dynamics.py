"""Implicit-Euler dynamics: steps per second on a ~19k-tet beam (SOFA's 18,954-tet beam benchmark:
~30 steps/s on CPU, ~300 on GPU).

    python benchmarks/bench_dynamics.py [--smoke | --quick] [--json PATH] [--solvers pardiso,cg,splu]
                                        [--steps N] [--mkl-threads N] [--taichi-threads N]

Beam 0.1 × 0.01 × 0.01 m as 88 × 6 × 6 hex cells = 19,008 tets (stable neo-Hookean, E = 5 MPa,
ν = 0.3, ρ = 1100 kg/m³), clamped at x = 0, gravity, dt = 0.01 s, Rayleigh mass 0.1 /s and
stiffness 0.01 s, plus a tip load of ±(beam weight) at 2 Hz so the beam keeps moving. Per step: exactly one Newton iteration (SOFA's linearised EulerImplicitSolver: one
assembly, factorisation and solve per step, whatever the residual) with the linear system solved
by PARDISO (exact), splu (exact), or CG to relative residual 1e-5; and a "newton ≤ 3, tol 1e-5"
variant that solves the nonlinear step to a relative residual of 1e-5 (0 iterations once the beam
is at rest). The first steps (pattern build,
symbolic analysis, kernel compile) are excluded. ``--quick``: 20 steps, PARDISO and CG;
``--smoke``: a 288-tet beam, 3 steps, PARDISO only (a few seconds; proves the script runs).
"""
import sys

sys.path.insert(0, __import__("os").path.dirname(__file__))
from _common import add_mode_arguments, mode_of, write_json  # noqa: E402
from _fem_common import add_thread_arguments, apply_thread_settings  # noqa: E402

THREADS = apply_thread_settings()

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from _fem_common import PhaseTimer, cantilever_scene, load_average  # noqa: E402


def bench(solver_name, steps, newton_iterations=1, tolerance=0.0, cells=(88, 6, 6)):
    from softsim.solver import ImplicitEuler
    scene = cantilever_scene(cells)
    integrator = ImplicitEuler(scene, 0.01, rayleigh_mass=0.1, rayleigh_stiffness=0.01,
                               newton_iterations=newton_iterations, tolerance=tolerance, linear_solver=solver_name)
    if solver_name == "cg":
        integrator.newton.linear.tolerance = 1e-5
    from softsim.forces import PointLoad
    tip_vertices = np.flatnonzero(np.isclose(scene.body.rest_positions[:, 0], 0.1))
    weight = float(scene.body.masses.sum()) * 9.81
    load = scene.add(PointLoad(tip_vertices, (0.0, 0.0, 0.0)))

    def drive(integrator, result):  # tip load ±weight at 2 Hz: the beam never comes to rest
        load.force[:, 2] = weight / len(tip_vertices) * np.sin(2 * np.pi * 2.0 * integrator.time)

    integrator.run(2, drive)  # warm-up: pattern, symbolic analysis, kernels
    timer = PhaseTimer()
    timer.install(integrator.newton)
    its = 0
    t0 = time.perf_counter()
    for r in integrator.run(steps, drive):
        its += r.iterations
    wall = time.perf_counter() - t0
    tip = np.isclose(scene.body.rest_positions[:, 0], 0.1)
    return dict(solver=solver_name, tets=scene.body.n_tets, newton_max=newton_iterations, steps=steps,
                steps_per_s=steps / wall, ms_per_step=1e3 * wall / steps, newton_per_step=its / steps,
                **{f"{k}_ms_per_step": 1e3 * v / steps for k, v in timer.t.items()},
                tip_mm=float(-scene.displacements[tip, 2].mean() * 1e3), sim_time_s=integrator.time)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_mode_arguments(parser, quick_help="20 steps, pardiso and cg, < 1 min",
                       smoke_help="288-tet beam, 3 steps, pardiso, a few seconds")
    parser.add_argument("--solvers", default=None, help="comma list (default pardiso,cg,splu; quick: "
                                                        "pardiso,cg; smoke: pardiso)")
    parser.add_argument("--steps", type=int, default=None)
    add_thread_arguments(parser)
    args = parser.parse_args()
    mode = mode_of(args)
    import softsim
    softsim.init(num_threads=THREADS["taichi_cpu_max_num_threads"])
    steps = args.steps or {"smoke": 3, "quick": 20, "full": 100}[mode]
    cells = (12, 2, 2) if mode == "smoke" else (88, 6, 6)
    default_solvers = {"smoke": "pardiso", "quick": "pardiso,cg", "full": "pardiso,cg,splu"}[mode]
    solvers = (args.solvers or default_solvers).split(",")
    print(f"threads: {THREADS}, load average at start {load_average():.2f}")
    if mode != "smoke":
        bench("pardiso", 1, cells=(6, 1, 1))  # compile kernels
    rows = []
    for s in solvers:
        rows.append(bench(s, steps if s != "splu" else max(5, steps // 5), cells=cells))
        print(f"  {s}: {rows[-1]['steps_per_s']:.1f} steps/s", flush=True)
    rows.append(bench("pardiso", steps if mode == "smoke" else max(5, steps // 2), newton_iterations=3,
                      tolerance=1e-5, cells=cells))
    print(f"\nimplicit Euler, dt = 0.01 s, {rows[0]['tets']:,}-tet beam (times per step in ms)")
    print(f"{'solver':8} {'newton≤':>7} {'steps':>5} {'steps/s':>8} {'ms/step':>8} {'newton/step':>11} "
          f"{'assembly':>9} {'factor':>7} {'solve':>7} {'eval':>7} {'tip mm':>8}")
    for r in rows:
        print(f"{r['solver']:8} {r['newton_max']:>7} {r['steps']:>5} {r['steps_per_s']:>8.1f} {r['ms_per_step']:>8.1f} "
              f"{r['newton_per_step']:>11.2f} {r['assembly_ms_per_step']:>9.1f} {r['factorization_ms_per_step']:>7.1f} "
              f"{r['solve_ms_per_step']:>7.1f} {r['evaluation_ms_per_step']:>7.1f} {r['tip_mm']:>8.4f}")
    print(f"load average at end {load_average():.2f}")
    write_json(args.json, "bench_dynamics", mode, rows, threads=THREADS)


if __name__ == "__main__":
    main()
