"""The first minute: time from process start to the first solved step of the SoftRobots finger
scene and of the default robot, with cold and warm caches, and the sparsity-pattern build.

    python benchmarks/bench_startup.py [--smoke | --quick] [--json PATH] [--scenes finger,inchworm]

Each start-up is a fresh ``python`` process (this script with ``--child SCENE``), timed from the
moment it is spawned to the end of its first solved step:

``finger``
    ``scenes/finger.py``: load the 4,400-tet SoftRobots mesh, fix the base, pull the cable by the
    first of the scene's ten increments (2 mm) and solve the static equilibrium;
``inchworm``
    the robot of ``softsim experiment --config quick`` (``[robot]`` of the quick preset, built
    as a collection worker builds it) and its first gait step (l1 = 15 mm, l2 = 10 mm).

"cold" runs with an empty Taichi offline cache (``TI_OFFLINE_CACHE_FILE_PATH``) and an empty
softsim cache (``SOFTSIM_CACHE_DIR``: meshes, warm-start libraries), both in a fresh temporary
folder; "warm" is the same again on the caches the cold run left. Each child reports its phases
(interpreter and imports, scene build, first step, a second step) and what Taichi compiled: the
number of kernel instances, the time in Taichi's Python front end (AST to IR, never cached) and
in their first launches (LLVM compilation, or loading it from the offline cache).

The pattern rows time the stiffness pattern of a cantilever beam (:func:`softsim.box_mesh`,
6·nx·ny·nz linear tets) at 2k to 100k tets: what the first solve of a new scene pays before its
first assembly (the CSR pattern, the gather order of the element blocks).

Targets (issue 30): cold <= 5 s and warm <= 2 s to the first finger step; pattern <= 0.3 s at
100k tets. ``--quick``: finger cold and warm, the inchworm on the user's own caches ("user"), patterns up
to 50k (< 1 min);
``--smoke``: the finger on the caches already there, the 2k pattern (seconds once Taichi's cache
is warm).
"""
import sys

sys.path.insert(0, __import__("os").path.dirname(__file__))
from _common import add_mode_arguments, machine, mode_of, write_json  # noqa: E402

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("finger", "inchworm")
TARGET_S = {("finger", "cold"): 5.0, ("finger", "warm"): 2.0}
PATTERN_TARGET_S = 0.3
PATTERN_CELLS = {"2k": (24, 4, 4), "10k": (46, 6, 6), "50k": (84, 10, 10), "100k": (116, 12, 12)}
INCHWORM_FIRST_STEP_MM = (15.0, 10.0)


# ---------------------------------------------------------------------------------------------
# the child process: one start-up, timed from inside
def _name(kernel) -> str:
    return f"{kernel.func.__module__}.{kernel.func.__qualname__}"


def _count_kernels():
    """Wrap Taichi's kernel front end and first launches; returns the dict they fill (``names``:
    kernel -> [instances, front-end s, first-launch s])."""
    from taichi.lang import kernel_impl

    stats = {"kernels": 0, "frontend_s": 0.0, "first_launch_s": 0.0, "names": {}}
    materialize, launch = kernel_impl.Kernel.materialize, kernel_impl.Kernel.launch_kernel
    launched = set()

    def timed_materialize(self, key=None, args=None, arg_features=None):
        new = (key if key is not None else (self.func, 0, self.autodiff_mode)) not in self.compiled_kernels
        t0 = time.perf_counter()
        out = materialize(self, key, args, arg_features)
        if new:
            elapsed = time.perf_counter() - t0
            stats["kernels"] += 1
            stats["frontend_s"] += elapsed
            entry = stats["names"].setdefault(_name(self), [0, 0.0, 0.0])
            entry[0] += 1
            entry[1] += elapsed
        return out

    def timed_launch(self, t_kernel, *args):
        if id(t_kernel) in launched:
            return launch(self, t_kernel, *args)
        launched.add(id(t_kernel))
        t0 = time.perf_counter()
        out = launch(self, t_kernel, *args)
        elapsed = time.perf_counter() - t0
        stats["first_launch_s"] += elapsed
        stats["names"].setdefault(_name(self), [0, 0.0, 0.0])[2] += elapsed
        return out

    kernel_impl.Kernel.materialize, kernel_impl.Kernel.launch_kernel = timed_materialize, timed_launch
    return stats


def _finger():
    import runpy
    module = runpy.run_path(str(ROOT / "scenes" / "finger.py"))
    t = {"imports": time.time()}
    scene, cable, tip = module["build_scene"]()
    t["build"] = time.time()
    step = module["MAX_PULL_MM"] / 10
    module["pull"](scene, cable, tip, [step])
    t["first_step"] = time.time()
    module["pull"](scene, cable, tip, [2 * step])
    t["second_step"] = time.time()
    return t


def _inchworm():
    from softsim.apps.experiment.config import load_config
    from softsim.apps.experiment.plan import robot_settings
    from softsim.apps.experiment.robots import make_robot
    from softsim.units import MM
    t = {"imports": time.time()}
    robot = make_robot(robot_settings(load_config("quick")))
    t["build"] = time.time()
    l1, l2 = INCHWORM_FIRST_STEP_MM
    robot.step(l1 * MM, l2 * MM)
    t["first_step"] = time.time()
    robot.step(l2 * MM, l1 * MM)
    t["second_step"] = time.time()
    return t


def child(scene: str, out: Path):
    """Run one start-up and write its milestones (epoch seconds) and kernel counts to ``out``."""
    started = time.time()
    import taichi  # noqa: F401  (imported first so that its kernels are counted from the start)
    stats = _count_kernels()
    t = {"finger": _finger, "inchworm": _inchworm}[scene]()
    stats["names"] = dict(sorted(stats["names"].items()))
    out.write_text(json.dumps({"child_started": started, **t, **stats}))


# ---------------------------------------------------------------------------------------------
# the parent: fresh processes, cold and warm caches
def startup(scene: str, caches: Path | None, timeout_s: float = 600.0) -> dict:
    """Spawn a child for ``scene`` (Taichi and softsim caches in ``caches``; None: the user's own)
    and return its phases in seconds from the spawn."""
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    if caches is not None:
        env["TI_OFFLINE_CACHE_FILE_PATH"] = str(caches / "taichi")
        env["SOFTSIM_CACHE_DIR"] = str(caches / "softsim")
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "child.json"
        spawned = time.time()
        proc = subprocess.run([sys.executable, __file__, "--child", scene, "--child-json", str(report)], env=env,
                              capture_output=True, text=True, timeout=timeout_s)
        if proc.returncode != 0:
            raise RuntimeError(f"{scene} start-up failed ({proc.returncode}):\n{proc.stdout[-2000:]}\n"
                               f"{proc.stderr[-3000:]}")
        r = json.loads(report.read_text())
    return {"interpreter_s": r["child_started"] - spawned, "imports_s": r["imports"] - spawned,
            "build_s": r["build"] - r["imports"], "first_step_s": r["first_step"] - r["build"],
            "to_first_step_s": r["first_step"] - spawned, "second_step_s": r["second_step"] - r["first_step"],
            "kernels": r["kernels"], "frontend_s": r["frontend_s"], "first_launch_s": r["first_launch_s"],
            "kernel_names": r["names"]}


def pattern_build(cells, repeats: int) -> dict:
    """Seconds to build the stiffness pattern of a cantilever of ``cells`` (best of ``repeats``)."""
    import numpy as np

    import softsim
    from softsim.solver.assembly import StiffnessAssembler

    class Body:   # what the assembler reads of a body: no fields, no kernels
        def __init__(self, mesh):
            self.mesh, self.n_dofs, self.dtype = mesh, 3 * mesh.n_vertices, np.float64

    body = Body(softsim.box_mesh((0, -0.005, -0.005), (0.1, 0.005, 0.005), cells))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        assembler = StiffnessAssembler(body)
        times.append(time.perf_counter() - t0)
    return {"tets": int(body.mesh.n_tets), "dofs": body.n_dofs, "nnz": int(assembler.nnz),
            "pattern_s": min(times)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_mode_arguments(parser, quick_help="finger cold + warm, inchworm on the user's caches, patterns to 50k: < 1 min",
                       smoke_help="the finger on the existing caches and the 2k pattern: seconds")
    parser.add_argument("--scenes", default=None, help="comma list of finger, inchworm (default: both)")
    parser.add_argument("--child", choices=SCENES, help=argparse.SUPPRESS)
    parser.add_argument("--child-json", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return child(args.child, args.child_json)
    mode = mode_of(args)
    scenes = args.scenes.split(",") if args.scenes else list(SCENES)
    unknown = sorted(set(scenes) - set(SCENES))
    if unknown:
        parser.error(f"unknown --scenes {', '.join(unknown)}; choose from {', '.join(SCENES)}")
    where = machine()
    print(f"{where['machine']}, {where['date']}, load average at start {where['load_average']:.2f}")
    plan = {"smoke": [("finger", "user")],
            "quick": [("finger", "cold"), ("finger", "warm"), ("inchworm", "user")],
            "full": [(s, c) for s in SCENES for c in ("cold", "warm")]}[mode]
    plan = [(s, c) for s, c in plan if s in scenes]
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_startup_") as tmp:
        for scene, caches in plan:
            folder = None if caches == "user" else Path(tmp) / scene
            row = {"scene": scene, "caches": caches, **startup(scene, folder)}
            target = TARGET_S.get((scene, caches))
            row["target_s"] = target
            rows.append(row)
            print(f"  {scene} {caches}: {row['to_first_step_s']:.1f} s to the first step", flush=True)
    print(f"\ntime from process start to the first solved step (s; {mode}, load average "
          f"{machine()['load_average']:.2f})")
    print(f"{'scene':9} {'caches':6} {'python':>6} {'imports':>7} {'build':>6} {'1st step':>8} {'total':>6} "
          f"{'target':>6} {'2nd step':>8} {'kernels':>7} {'front end':>9} {'1st launch':>10}")
    for r in rows:
        print(f"{r['scene']:9} {r['caches']:6} {r['interpreter_s']:>6.2f} {r['imports_s']:>7.2f} {r['build_s']:>6.2f} "
              f"{r['first_step_s']:>8.2f} {r['to_first_step_s']:>6.2f} "
              f"{'' if r['target_s'] is None else format(r['target_s'], '.1f'):>6} {r['second_step_s']:>8.2f} "
              f"{r['kernels']:>7} {r['frontend_s']:>9.2f} {r['first_launch_s']:>10.2f}")
    sizes = {"smoke": ["2k"], "quick": ["2k", "10k", "50k"], "full": list(PATTERN_CELLS)}[mode]
    import softsim
    softsim.init()
    patterns = [pattern_build(PATTERN_CELLS[s], repeats=1 if mode == "smoke" else 3) for s in sizes]
    print("\nstiffness pattern build (linear tets, best of repeats)")
    print(f"{'tets':>7} {'dofs':>7} {'nnz':>9} {'seconds':>8} {'target':>6}")
    for p in patterns:
        print(f"{p['tets']:>7} {p['dofs']:>7} {p['nnz']:>9} {p['pattern_s']:>8.3f} "
              f"{PATTERN_TARGET_S if p['tets'] >= 90_000 else '':>6}")
    write_json(args.json, "bench_startup", mode, rows, patterns=patterns, pattern_target_s=PATTERN_TARGET_S,
               **where, load_average_end=machine()["load_average"])


if __name__ == "__main__":
    main()
