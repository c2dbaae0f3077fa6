"""Run the benchmarks whose figures the documentation quotes and keep their JSON under
``docs/results/bench/`` (``docs/tools/render_results.py`` turns them into tables).

    python docs/tools/run_benchmarks.py                 # every benchmark below, --quick
    python docs/tools/run_benchmarks.py bench_dynamics  # one (its full run: --full)

Each file is the benchmark's own ``--json`` output plus, where the benchmark does not record
them itself, the UTC date, the machine and its load (``benchmarks/_common.py: machine()``), the
exact command and its wall time. Nothing in these files is typed by hand.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "docs" / "results" / "bench"
#: benchmark script -> extra arguments of the documented run (besides the mode flag)
BENCHMARKS = {
    "bench_mesh": [], "bench_static": [], "bench_dynamics": [], "bench_cantilever_convergence": [],
    "bench_pneumatic": [], "bench_contact": [], "bench_gait": [], "bench_learning": [],
    "bench_collection": [], "bench_newton": [], "roofline": [], "bench_convergence": [],
}


def run(name: str, mode: str) -> Path:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from _common import machine

    flag = [] if mode == "full" else [f"--{mode}"]
    with tempfile.TemporaryDirectory() as tmp:
        json_path = Path(tmp) / f"{name}.json"
        argv = [f"benchmarks/{name}.py", *flag, *BENCHMARKS[name]]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
        started = machine()
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, *argv, "--json", str(json_path)], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=3600)
        wall = time.perf_counter() - t0
        if proc.returncode != 0 or not json_path.is_file():
            raise RuntimeError(f"{name} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
        payload = json.loads(json_path.read_text())
    for key, value in started.items():
        payload.setdefault(key, value)
    payload.setdefault("command", "python " + " ".join(argv))
    payload.setdefault("wall_s", round(wall, 1))
    OUT.mkdir(parents=True, exist_ok=True)
    target = OUT / f"{name}.json"
    target.write_text(json.dumps(payload, indent=1, default=float) + "\n")
    return target


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", metavar="BENCHMARK",
                        help=f"benchmarks to run (default all: {', '.join(BENCHMARKS)})")
    parser.add_argument("--mode", choices=("smoke", "quick", "full"), default="quick")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.names) - set(BENCHMARKS))
    if unknown:
        parser.error(f"no such benchmark: {', '.join(unknown)} (choose from {', '.join(sorted(BENCHMARKS))})")
    failed = []
    for name in args.names or list(BENCHMARKS):
        try:
            print(f"{name}: {run(name, args.mode).relative_to(ROOT)}", flush=True)
        except (RuntimeError, subprocess.TimeoutExpired) as exc:
            failed.append(name)
            print(f"{name}: FAILED {exc}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
