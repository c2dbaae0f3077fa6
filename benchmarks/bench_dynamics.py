"""Implicit-Euler dynamics: steps per second on a ~19k-tet beam, linear-solver strategies side by
side (SOFA's 18,954-tet beam benchmark: ~30 steps/s on CPU, ~300 on GPU).

    python benchmarks/bench_dynamics.py [--smoke | --quick] [--json PATH] [--solvers a,b,...]
                                        [--steps N] [--arch cpu|cuda|...] [--no-scaling]
                                        [--mkl-threads N] [--taichi-threads N]

Beam 0.1 × 0.01 × 0.01 m as 88 × 6 × 6 hex cells = 19,008 tets (stable neo-Hookean, E = 5 MPa,
ν = 0.3, ρ = 1100 kg/m³), clamped at x = 0, gravity, dt = 0.01 s, Rayleigh mass 0.1 /s and
stiffness 0.01 s, plus a tip load of ±(beam weight) at 2 Hz so the beam keeps moving.

Strategies (``--solvers``, names of :data:`STRATEGIES`):

- ``auto``: ``ImplicitEuler``'s default (``linear_solver="auto"``), which for this scene (one
  iteration per step, no constraint, no contact) is ``"warp_pcg_fast"`` (``wpcg1_f32`` below);
- ``exact1``: exactly one Newton iteration per step with a fresh PARDISO factorisation (SOFA's
  linearised EulerImplicitSolver; the default until the solver memory became part of the state);
- ``stale``: stale-Hessian (modified) Newton, ``linear_solver="stale"``: the factorisation of an
  earlier iteration or step is reused until an iteration contracts by less than 4
  (‖dx_k‖/‖dx_(k−1)‖ > 0.25), a line search fails or the pattern changes
  (:mod:`softsim.solver.linear.reuse`); iterations until the relative residual is 1e-3 (≤ 6);
- ``warp``: the same with ``linear_solver="stale_warp"``: the stored factorisation is turned by
  the node rotations since it was made (W K⁰⁻¹ Wᵀ, W = diag(R_v R⁰_vᵀ)), so the rotation of a
  moving beam does not spoil it;
- ``pcg1``: one Newton iteration per step, the system solved by CG preconditioned with the
  PARDISO factorisation of an earlier step (``"pardiso_pcg"``, relative residual 1e-6,
  refactorised when CG needs more than 8 iterations); ``pcg1_1e3``: the same to 1e-3 (an
  inexact linear solve); ``wpcg1``, ``wpcg1_1e3``, ``wpcg1_1e2``: the same with ``"warp_pcg"``
  (to 1e-6, 1e-3, 1e-2), the stored factorisation turned by the node rotations since it was
  made, K applied matrix-free (per-element stiffnesses, assembled only for a fresh
  factorisation) and CG warm-started from the previous steps' solutions; ``wpcg1_f32``:
  ``"warp_pcg_fast"``, ``wpcg1_1e3`` with the factorisation in single precision;
  ``wpcg1_asm``: ``wpcg1_1e3`` as the previous release ran it (assembled K, CG from zero);
- ``exact3``: exact Newton to a relative residual 1e-5 (≤ 3 iterations);
- ``cg1``: one iteration, Taichi block-Jacobi CG to 1e-5 (the solver that also runs on a GPU);
- ``amg1``: one iteration, CG preconditioned by pyamg smoothed aggregation to 1e-6 (hierarchy
  reused until iterations grow by 1.5×); ``splu1``: one iteration with SuperLU.

The strategies are stepped *interleaved* (a few steps of each in turn, each on its own scene),
so that the load of a shared machine hits them alike. Accuracy: the tip's mean displacement
(x, y, z) over the run against a reference run (exact Newton to a relative residual 1e-9 every
step), as max |tip − tip_ref| / max |tip_ref| in %; the target is 1 % over 1 s (100 steps, the
full run). Per phase (ms per step): ``damping`` (the Rayleigh stiffness matrix at the start of a
step: corotation kernel and gather), ``assembly`` (Hessian kernels and gather into the CSR
values; matrix-free: the per-element stiffnesses), ``factor`` (incl. the node rotations of a
warped solver), ``solve`` (incl. CG and its products), ``eval`` (energies and gradients, incl.
the line search); ``cg/st``: CG iterations per step of the CG solvers (nan for direct ones);
``vs exact1``: the tip path against ``exact1``'s, the step it must match. The first two steps (pattern build, symbolic analysis, kernel compilation) are not
timed. Then the scaling of ms/step with the mesh size (2k to 100k tets; ``--quick`` stops at
10k) for the exact step and ``--default`` (warp and auto). ``--quick``: 20 steps of exact1,
warp, wpcg1_asm, wpcg1_1e3, auto; ``--smoke``: a 288-tet beam, 3 steps, exact1, stale, warp
and auto, no scaling (a few seconds).

GPU: ``--arch cuda`` runs the Taichi kernels on the device (PARDISO, SuperLU and pyamg stay on
the host; ``cg1`` is the all-device solver); the run is skipped with a message, exit code 0, when
the arch is not available here.
"""
import sys

sys.path.insert(0, __import__("os").path.dirname(__file__))
from _common import add_mode_arguments, mode_of, write_json  # noqa: E402
from _fem_common import add_thread_arguments, apply_thread_settings  # noqa: E402

THREADS = apply_thread_settings()

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from _fem_common import NewtonPhaseTimer, cantilever_scene, load_average  # noqa: E402

DT = 0.01
#: strategy -> (linear solver, Newton iterations at most, tolerance, solver options)
STRATEGIES = {
    "auto": ("auto", 1, 0.0, {}),   # ImplicitEuler's default: warp_pcg_fast for this scene
    "exact1": ("pardiso", 1, 0.0, {}),
    "stale": ("stale", 6, 1e-3, {}),
    "warp": ("stale_warp", 6, 1e-3, {}),
    "pcg1": ("pardiso_pcg", 1, 0.0, {"tolerance": 1e-6, "max_cg_iterations": 8}),
    "pcg1_1e3": ("pardiso_pcg", 1, 0.0, {"tolerance": 1e-3, "max_cg_iterations": 8}),
    "wpcg1": ("warp_pcg", 1, 0.0, {"tolerance": 1e-6, "max_cg_iterations": 8}),
    "wpcg1_1e3": ("warp_pcg", 1, 0.0, {"tolerance": 1e-3, "max_cg_iterations": 8}),
    "wpcg1_1e2": ("warp_pcg", 1, 0.0, {"tolerance": 1e-2, "max_cg_iterations": 8}),
    "wpcg1_f32": ("warp_pcg_fast", 1, 0.0, {}),   # tolerance 1e-3, single-precision factorisation
    "wpcg1_asm": ("warp_pcg", 1, 0.0, {"tolerance": 1e-3, "max_cg_iterations": 8, "matrix_free": False,
                                       "warm_start": False}),
    "exact3": ("pardiso", 3, 1e-5, {}),
    "cg1": ("cg", 1, 0.0, {"tolerance": 1e-5}),
    "amg1": ("amg", 1, 0.0, {"tolerance": 1e-6}),
    "splu1": ("splu", 1, 0.0, {}),
}
REFERENCE = ("pardiso", 30, 1e-9, {})
SIZES = {"2k": (24, 4, 4), "10k": (46, 6, 6), "19k": (88, 6, 6), "50k": (84, 10, 10), "100k": (116, 12, 12)}


class Run:
    """One strategy on its own driven beam."""

    def __init__(self, name, cells, strategy):
        from softsim.forces import PointLoad
        from softsim.solver import ImplicitEuler
        from softsim.solver.linear.registry import SOLVERS
        solver, iterations, tolerance, options = strategy
        self.name, self.solver = name, solver
        self.scene = scene = cantilever_scene(cells)
        self.integrator = ImplicitEuler(scene, DT, rayleigh_mass=0.1, rayleigh_stiffness=0.01,
                                        newton_iterations=iterations, tolerance=tolerance, linear_solver=solver)
        if options:
            self.integrator.newton.linear = SOLVERS[solver](**options)
        self.tip = np.flatnonzero(np.isclose(scene.body.rest_positions[:, 0], 0.1))
        self.weight = float(scene.body.masses.sum()) * 9.81
        self.load = scene.add(PointLoad(self.tip, (0.0, 0.0, 0.0)))
        self.timer = NewtonPhaseTimer()
        self.path, self.wall, self.timed_steps, self.iterations, self.factorizations = [], 0.0, 0, 0, 0

    def step(self, n, timed=True):
        integ = self.integrator
        if timed and not self.timer.installed:
            linear = integ.step_strategy().linear   # "auto": the strategy of this scene's steps
            self.timer.install(integ.newton, integ._damping, linear=linear)
            rule = getattr(linear, "rule", None)   # reuse solvers count real factorisations
            self._rule_start = None if rule is None else rule.factorizations
            self._cg_start = getattr(linear, "cg_iterations", None)   # the CG solvers count theirs
        for _ in range(n):
            # tip load ±weight at 2 Hz: the beam never comes to rest
            self.load.force[:, 2] = self.weight / len(self.tip) * np.sin(2 * np.pi * 2.0 * integ.time)
            t0 = time.perf_counter()
            r = integ.step()
            if timed:
                self.wall += time.perf_counter() - t0
                self.timed_steps += 1
                self.iterations += r.iterations
                self.factorizations += r.factorizations
            self.path.append(self.scene.displacements[self.tip].mean(axis=0))

    def row(self, reference=None):
        n = max(self.timed_steps, 1)
        path = np.array(self.path)
        err = float("nan")
        if reference is not None:
            ref = np.array(reference[:len(path)])
            err = float(np.abs(path - ref).max() / np.abs(ref).max() * 100)
        used = self.integrator.step_strategy().linear
        linear = getattr(used, "name", self.solver)   # "auto": the one it took
        return dict(solver=self.name, linear_solver=linear, tets=self.scene.body.n_tets,
                    newton_max=self.integrator.newton.max_iterations, tolerance=self.integrator.newton.tolerance,
                    steps=self.timed_steps, steps_per_s=self.timed_steps / max(self.wall, 1e-12),
                    ms_per_step=1e3 * self.wall / n, newton_per_step=self.iterations / n,
                    factorizations_per_step=(self.factorizations if getattr(self, "_rule_start", None) is None
                                             else used.rule.factorizations -
                                             self._rule_start) / n,
                    cg_iterations_per_step=(float("nan") if getattr(self, "_cg_start", None) is None else
                                            (used.cg_iterations - self._cg_start) / n),
                    **{f"{k}_ms_per_step": 1e3 * v / n for k, v in self.timer.t.items()},
                    tip_mm=float(-path[-1, 2] * 1e3), error_pct=err, sim_time_s=self.integrator.time)


def compare(names, cells, steps, chunk, reference_steps):
    runs = [Run(name, cells, STRATEGIES[name]) for name in names]
    for r in runs:
        r.step(2, timed=False)                      # pattern, symbolic analysis, kernels
    done = 0
    while done < steps:
        k = min(chunk, steps - done)
        for r in runs:
            r.step(k)
        done += k
    ref = Run("reference", cells, REFERENCE)
    t0 = time.perf_counter()
    ref.step(reference_steps + 2, timed=False)
    ref_ms = 1e3 * (time.perf_counter() - t0) / (reference_steps + 2)
    return [r.row(ref.path) for r in runs], ref_ms, {r.name: np.array(r.path) for r in runs}


def scaling(names, sizes, steps):
    rows = []
    for label in sizes:
        for name in names:
            run = Run(name, SIZES[label], STRATEGIES[name])
            run.step(2, timed=False)
            run.step(steps)
            row = run.row()
            rows.append({k: row[k] for k in ("solver", "tets", "steps", "ms_per_step", "newton_per_step",
                                              "factorizations_per_step", "factorization_ms_per_step")})
            print(f"  scaling {label:>4} {name:7} {row['tets']:>7,} tets {row['ms_per_step']:8.1f} ms/step", flush=True)
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_mode_arguments(parser, quick_help="20 steps of exact1, warp, wpcg1_asm, wpcg1_1e3, auto; scaling 2k-10k",
                       smoke_help="288-tet beam, 3 steps, exact1, stale, warp, auto, a few seconds")
    parser.add_argument("--solvers", default=None, help=f"comma list of {', '.join(STRATEGIES)} (default: full "
                                                        "exact1,stale,warp,pcg1,pcg1_1e3,wpcg1,wpcg1_asm,wpcg1_1e3,wpcg1_1e2,"
                                                        "wpcg1_f32,auto,exact3,cg1; quick: exact1,warp,wpcg1_asm,wpcg1_1e3,"
                                                        "auto; smoke: exact1,stale,warp,auto)")
    parser.add_argument("--steps", type=int, default=None, help="timed steps per strategy (default full 100 = 1 s, "
                                                                "quick 20, smoke 3)")
    parser.add_argument("--arch", default="cpu", help="Taichi arch (cpu default; cuda etc. skip cleanly where absent)")
    parser.add_argument("--no-scaling", action="store_true", help="skip the mesh-size scaling table")
    parser.add_argument("--default", default="warp,auto",
                        help="comma list of the strategies whose scaling is reported next to exact1 (default "
                             "warp, the stale-Newton choice, and auto, the default step: wpcg1_f32 here)")
    parser.add_argument("--scaling-sizes", default=None, help=f"comma list of {', '.join(SIZES)} (default: full all, "
                                                              "quick 2k,10k)")
    add_thread_arguments(parser)
    args = parser.parse_args()
    mode = mode_of(args)
    import softsim
    from softsim.backend import BackendError
    try:
        softsim.init(arch=args.arch, num_threads=THREADS["taichi_cpu_max_num_threads"])
    except BackendError as exc:
        print(f"skipped: {exc}")
        write_json(args.json, "bench_dynamics", mode, [], threads=THREADS, skipped=str(exc), arch=args.arch)
        return
    steps = args.steps or {"smoke": 3, "quick": 20, "full": 100}[mode]
    cells = (12, 2, 2) if mode == "smoke" else SIZES["19k"]
    default = {"smoke": "exact1,stale,warp,auto", "quick": "exact1,warp,wpcg1_asm,wpcg1_1e3,auto",
               "full": "exact1,stale,warp,pcg1,pcg1_1e3,wpcg1,wpcg1_asm,wpcg1_1e3,wpcg1_1e2,wpcg1_f32,auto,exact3,cg1"}
    names = (args.solvers or default[mode]).split(",")
    unknown = [n for n in names if n not in STRATEGIES]
    unknown += [n for n in args.default.split(",") if n not in STRATEGIES]
    if unknown:
        parser.error(f"unknown strategy {unknown[0]!r}; expected one of {', '.join(STRATEGIES)}")
    print(f"threads: {THREADS}, arch {softsim.backend.settings()['arch']}, load average at start {load_average():.2f}")
    if mode != "smoke":
        Run("warm-up", (6, 1, 1), STRATEGIES["exact1"]).step(2, timed=False)  # compile kernels
    rows, ref_ms, paths = compare(names, cells, steps, chunk=1 if mode == "smoke" else 5, reference_steps=steps)
    print(f"\nimplicit Euler, dt = {DT} s, {rows[0]['tets']:,}-tet beam, {steps} steps ({steps * DT:.2g} s), "
          f"interleaved; ms per step; error: tip path vs exact Newton (1e-9), % of its largest |tip|")
    print(f"{'strategy':9} {'solver':13} {'newton≤':>7} {'steps/s':>8} {'ms/step':>8} {'speed-up':>8} {'newton':>6} "
          f"{'factor/st':>9} {'cg/st':>5} {'damping':>8} {'assembly':>8} {'factor':>7} {'solve':>7} {'eval':>7} {'error %':>8} "
          f"{'vs exact1':>9} {'tip mm':>8}")
    base = next((r["ms_per_step"] for r in rows if r["solver"] == "exact1"), rows[0]["ms_per_step"])
    exact_path = paths.get("exact1")
    for r in rows:
        r["speedup_vs_exact1"] = base / r["ms_per_step"]
        r["vs_exact1_pct"] = (float(np.abs(paths[r["solver"]] - exact_path).max() / np.abs(exact_path).max() * 100)
                              if exact_path is not None else float("nan"))
        print(f"{r['solver']:9} {r['linear_solver']:13} {r['newton_max']:>7} {r['steps_per_s']:>8.1f} "
              f"{r['ms_per_step']:>8.1f} {r['speedup_vs_exact1']:>7.2f}x {r['newton_per_step']:>6.2f} "
              f"{r['factorizations_per_step']:>9.2f} {r['cg_iterations_per_step']:>5.2f} {r['damping_ms_per_step']:>8.1f} "
              f"{r['assembly_ms_per_step']:>8.1f} {r['factorization_ms_per_step']:>7.1f} {r['solve_ms_per_step']:>7.1f} "
              f"{r['evaluation_ms_per_step']:>7.1f} {r['error_pct']:>8.3f} {r['vs_exact1_pct']:>8.4f}% {r['tip_mm']:>8.4f}")
    print(f"reference (exact Newton to 1e-9): {ref_ms:.1f} ms/step")
    scale = []
    if mode != "smoke" and not args.no_scaling:
        print(f"\nscaling (ms per step; {5 if mode == 'quick' else 10} timed steps each)")
        sizes = (args.scaling_sizes.split(",") if args.scaling_sizes else ("2k", "10k") if mode == "quick" else
                 tuple(SIZES))
        if any(size not in SIZES for size in sizes):
            parser.error(f"--scaling-sizes: expected names among {', '.join(SIZES)}, got {args.scaling_sizes!r}")
        scale = scaling(sorted({"exact1", *args.default.split(",")}), sizes, 5 if mode == "quick" else 10)
    print(f"load average at end {load_average():.2f}")
    write_json(args.json, "bench_dynamics", mode, rows, threads=THREADS, reference_ms_per_step=ref_ms,
               scaling=scale, arch=softsim.backend.settings()["arch"], dt_s=DT)


if __name__ == "__main__":
    main()
