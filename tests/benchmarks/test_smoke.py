"""Every benchmark script still runs: each ``benchmarks/*.py`` (helpers starting with ``_``
excluded) is run as a user runs it, ``python benchmarks/NAME.py --smoke --json PATH``, in a
subprocess; it must exit 0, print a table, and write JSON with the shared envelope
``{"benchmark": NAME, "mode": "smoke", "rows": [...]}`` plus the figures it exists to report.

The scripts are discovered by globbing, so a new benchmark without ``--smoke`` (or whose smoke
run crashes, or that forgets ``--json``) fails here. They run two at a time. Cost: about 45 s of
CPU for the seven scripts, most of it the start of each process (imports ~2 s, Taichi's kernel
compilation ~3-6 s per FEM script), so ~25 s of wall time on two idle cores.
"""
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCHMARKS = sorted(p for p in (ROOT / "benchmarks").glob("*.py") if not p.name.startswith("_"))
TIMEOUT_S = 300  # per script; a smoke run takes seconds, so this only catches hangs

#: what each known benchmark's JSON must hold besides the envelope: (top-level keys, keys of every row)
EXPECTED = {
    "analysis_turns": ({"date", "machine", "tets"},
                       {"model", "l1_mm", "l2_mm", "stride_mm", "turn_deg", "bend_at_pull_deg", "phases"}),
    "bench_calibration": ({"date", "machine", "load_average"},
                          {"setup", "tets", "forward_s", "sensitivity_s", "fit_s", "iterations", "iteration_vs_forward"}),
    "bench_collection": ({"median_step_s", "mean_step_s", "extrapolated", "steps"}, {"median_step_s", "wall_s"}),
    "bench_dynamics": ({"threads"}, {"solver", "tets", "steps_per_s", "ms_per_step", "tip_mm"}),
    "bench_inverse": ({"steps", "backends", "qps", "load_average"},
                      {"scene", "tets", "actuators", "sensitivity_s", "fresh_s", "qp_s", "forward_s", "ratio",
                       "ratio_fresh", "max_tracking_error_mm"}),
    "bench_gait": ({"configurations", "accuracy", "steps"}, {"configuration", "tets", "median_step_ms", "phases"}),
    "bench_learning": ({"us_per_update", "updates", "max_abs_weight_diff_vs_dense"}, {"row", "updates", "wall_s"}),
    "bench_newton": ({"g", "threads"}, {"tets", "method", "iterations", "wall_s", "relaxed", "returns"}),
    "bench_mesh": ({"repeat"}, {"case", "tets", "seconds", "min_dihedral_deg"}),
    "bench_startup": ({"date", "machine", "patterns", "pattern_target_s"},
                      {"scene", "caches", "to_first_step_s", "first_step_s", "kernels", "frontend_s"}),
    "bench_static": ({"threads", "pardiso_mtype", "peak_rss_mb"}, {"tets", "solver", "iterations", "warm_s"}),
    "bench_viewer_open": ({"date", "machine", "medians"}, {"run", "frames", "to_first_frame_s"}),
    "roofline": ({"copy_bandwidth_gb_s"}, {"kernel", "tets", "ms", "gb_per_s", "fraction_of_bandwidth"}),
}


def _run(script: Path, out: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    return subprocess.run([sys.executable, str(script), "--smoke", "--json", str(out)], cwd=out.parent, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT_S)


@pytest.fixture(scope="module")
def smoke_runs(request, tmp_path_factory):
    """``{name: (future of the CompletedProcess, json path)}``: the selected scripts, all started
    at once, two at a time."""
    selected = {item.callspec.params["script"] for item in request.session.items
                if getattr(item, "originalname", None) == "test_smoke_run_exits_0_prints_a_table_and_writes_json"}
    pool = ThreadPoolExecutor(max_workers=2)
    futures = {}
    for script in sorted(selected):
        out = tmp_path_factory.mktemp(script.stem) / f"{script.stem}.json"
        futures[script.stem] = (pool.submit(_run, script, out), out)
    yield futures
    pool.shutdown(wait=True, cancel_futures=True)


def test_the_benchmarks_are_discovered():
    assert {p.stem for p in BENCHMARKS} >= set(EXPECTED), "a known benchmark script disappeared"


@pytest.mark.parametrize("script", BENCHMARKS, ids=lambda p: p.stem)
def test_uses_the_shared_command_line(script):
    """--smoke / --quick / --json come from one helper, so every script offers all three the same way."""
    assert "add_mode_arguments(" in script.read_text(), (
        f"{script.name} must define its flags with benchmarks/_common.add_mode_arguments (--smoke, --quick, --json)")


@pytest.mark.parametrize("script", BENCHMARKS, ids=lambda p: p.stem)
def test_smoke_run_exits_0_prints_a_table_and_writes_json(script, smoke_runs):
    future, out = smoke_runs[script.stem]
    proc = future.result()
    assert proc.returncode == 0, (f"{script.name} --smoke exited {proc.returncode}:\n"
                                  f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    table = [line for line in proc.stdout.splitlines() if len(line.split()) >= 3]
    assert len(table) >= 2, f"{script.name} printed no table:\n{proc.stdout[-2000:]}"
    assert out.is_file(), f"{script.name} --smoke --json {out.name} wrote no file"
    data = json.loads(out.read_text())
    assert data["benchmark"] == script.stem and data["mode"] == "smoke"
    assert isinstance(data["rows"], list) and data["rows"], f"{script.name}: no rows in the JSON"
    top, row_keys = EXPECTED.get(script.stem, (set(), set()))
    assert top <= set(data), f"{script.name}: JSON lacks {sorted(top - set(data))}"
    for row in data["rows"]:
        assert row_keys <= set(row), f"{script.name}: a row lacks {sorted(row_keys - set(row))}"
