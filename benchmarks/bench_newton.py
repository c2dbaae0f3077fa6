"""Newton's iteration count on a cantilever bent far by its own weight, against full-step Newton.

    python benchmarks/bench_newton.py [--smoke | --quick] [--json PATH] [--g G] [--sizes 2k,10k,20k]

Scene: the 0.1 × 0.01 × 0.01 m beam of ``bench_static.py`` (E = 5 MPa, ν = 0.3, ρ = 1100 kg/m³,
stable neo-Hookean, clamped at x = 0) under G × 9.81 m/s² (default 8 g: tip sag ≈ 17–23 % of the
length), solved from rest to relative residual 1e-8. Rows, per mesh: full-step Newton (exact
Hessian, Bunch–Kaufman where indefinite, no line search: the reference count), the static solver
with the monotone backtracking line search (``watchdog_steps=0``, the default) and with
the watchdog line search (``watchdog_steps=2``), each with ``hessian="auto"`` and
``"exact"``: iterations, wall time (warm: kernels compiled), relaxed steps, watchdog returns,
projected iterations, trial points, and the accepted step length α of every iteration.

``--quick``: 2k and 10k tets; ``--smoke``: 288 tets (a few seconds); full: 2k, 10k, 20k.
"""
import sys

sys.path.insert(0, __import__("os").path.dirname(__file__))
from _common import add_mode_arguments, mode_of, write_json  # noqa: E402
from _fem_common import apply_thread_settings, load_average  # noqa: E402

THREADS = apply_thread_settings()

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

SIZES = {"smoke": (12, 2, 2), "2k": (24, 4, 4), "10k": (46, 6, 6), "20k": (58, 8, 8)}
L, SIDE = 0.1, 0.01


def beam(cells, g_factor, **solver_options):
    import softsim
    from softsim.body import SoftBody
    from softsim.constraints import FixedBox
    from softsim.material import Material
    from softsim.scene import Scene
    mesh = softsim.box_mesh((0, -SIDE / 2, -SIDE / 2), (L, SIDE / 2, SIDE / 2), cells)
    scene = Scene(SoftBody(mesh, Material(5e6, 0.3, 1100.0)), gravity=(0, 0, -9.81 * g_factor), **solver_options)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1), name="clamp"))
    return scene


def tip_sag_mm(scene):
    tip = np.isclose(scene.body.rest_positions[:, 0], L)
    return float(-scene.displacements[tip, 2].mean()) * 1e3


def full_step_newton(scene, tolerance=1e-8, max_iterations=40):
    """Plain Newton on the scene's energy (the solver's Problem): exact Hessian (Bunch–Kaufman
    where indefinite), full steps, the solver's convergence test. Returns (iterations, wall s)."""
    newton = scene.static_solver.newton
    p, linear = newton.problem, newton.strategy.linear
    t0 = time.perf_counter()
    u, T, active = p.begin()
    for it in range(max_iterations + 1):
        energy, g, f_int, f_ext, x = p.evaluate(u)
        vals, jacs = p.constraint_state(x)
        rel = p.residual(g, vals, jacs, T, active, f_int, f_ext)[1]
        if rel <= max(tolerance, p.roundoff_rel):
            break
        K = p.matrix(p.assemble(x, T, active))
        fact = linear.factorize(K, p.pattern.id)
        if fact.solve is None or (fact.negative_eigenvalues or 0) > 0:
            fact = linear.factorize(K, p.pattern.id, indefinite=True)
        dx, T, active = p.kkt_step(fact, g, vals, jacs, active)
        u = u + dx.reshape(-1, 3)
    else:
        it = None
    p.end(u, T, active)
    p.end_solve()
    return it, time.perf_counter() - t0, energy


def record_steps(scene):
    """The trial step lengths α of each line search, [[α, ...], ...] (the last one of each was
    accepted): wraps the problem's ``max_step`` (called once per search) and ``trial``."""
    p = scene.static_solver.newton.problem
    searches = []
    max_step, trial = p.max_step, p.trial

    def starting(x, dx):
        searches.append([])
        return max_step(x, dx)

    def recording(u, alpha, dx):
        searches[-1].append(alpha)
        return trial(u, alpha, dx)
    p.max_step, p.trial = starting, recording
    return searches


def solver_row(cells, g_factor, hessian, watchdog):
    scene = beam(cells, g_factor, watchdog_steps=watchdog)
    tried = record_steps(scene)
    t0 = time.perf_counter()
    r = scene.solve_static(options={"hessian": hessian})
    wall = time.perf_counter() - t0
    return dict(tets=scene.body.n_tets, method=f"{f'watchdog {watchdog}' if watchdog else 'monotone'} {hessian}",
                iterations=r.iterations, wall_s=wall, load_steps=r.load_steps, relaxed=r.relaxed_steps,
                returns=r.watchdog_returns, projected=r.projected_iterations, trials=sum(map(len, tried)),
                energy_J=r.energy, tip_sag_mm=tip_sag_mm(scene), accepted_steps=[t[-1] for t in tried])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_mode_arguments(parser, quick_help="2k and 10k tets, < 1 min", smoke_help="288 tets, a few seconds")
    parser.add_argument("--g", type=float, default=8.0, help="gravity in units of 9.81 m/s² (default 8)")
    parser.add_argument("--sizes", default=None, help="comma list of 2k,10k,20k")
    args = parser.parse_args()
    mode = mode_of(args)
    import softsim
    softsim.init(num_threads=THREADS["taichi_cpu_max_num_threads"])
    sizes = args.sizes.split(",") if args.sizes else {"smoke": ["smoke"], "quick": ["2k", "10k"],
                                                      "full": ["2k", "10k", "20k"]}[mode]
    unknown = sorted(set(sizes) - set(SIZES))
    if unknown:
        parser.error(f"unknown --sizes {', '.join(unknown)}; choose from {', '.join(SIZES)}")
    print(f"threads: {THREADS}, load average at start {load_average():.2f}")
    beam((4, 1, 1), 1.0).solve_static()          # compile the Taichi kernels
    rows = []
    for size in sizes:
        cells = SIZES[size]
        scene = beam(cells, args.g)
        its, wall, energy = full_step_newton(scene)
        rows.append(dict(tets=scene.body.n_tets, method="full-step Newton", iterations=its, wall_s=wall,
                         load_steps=1, relaxed=0, returns=0, projected=0, trials=its, energy_J=energy,
                         tip_sag_mm=tip_sag_mm(scene), accepted_steps=[1.0] * (its or 0)))
        for watchdog in (0, 2):
            for hessian in ("auto", "exact"):
                rows.append(solver_row(cells, args.g, hessian, watchdog))
    print(f"\ncantilever at {args.g:g} g from rest to relative residual 1e-8 (Taichi kernels compiled; "
          f"each row a fresh scene)")
    print(f"{'tets':>6} {'method':18} {'iters':>5} {'wall s':>7} {'loads':>5} {'relaxed':>7} {'returns':>7} "
          f"{'projected':>9} {'trials':>6} {'tip sag mm':>10} {'energy J':>13}")
    for r in rows:
        print(f"{r['tets']:>6} {r['method']:18} {r['iterations']!s:>5} {r['wall_s']:>7.3f} {r['load_steps']:>5} "
              f"{r['relaxed']:>7} {r['returns']:>7} {r['projected']:>9} {r['trials']!s:>6} {r['tip_sag_mm']:>10.4f} "
              f"{r['energy_J']:>13.6e}")
    print("\naccepted step length α of every iteration")
    for r in rows:
        print(f"{r['tets']:>6} {r['method']:18} " + " ".join(f"{a:.3g}" for a in r["accepted_steps"]))
    print(f"load average at end {load_average():.2f}")
    write_json(args.json, "bench_newton", mode, rows, g=args.g, threads=THREADS)


if __name__ == "__main__":
    main()
