"""``bench_convergence.py --quick`` stays a quick run: under a minute, on a loaded 2-core machine too
(the promise of ``benchmarks/_common.py``). Running it here would cost that minute, so these tests
hold its sizes to what was measured to fit: 57 s of wall time at load average 11 on two cores (18 s
of CPU). A cold gait step on a quadratic inchworm mesh takes 10-30 s there, so the quick gait has none;
the mesh-converged quadratic reference (a minute and more) is the full run's.
"""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_convergence  # noqa: E402


def test_the_quick_gait_has_no_quadratic_mesh():
    quick = bench_convergence.GAIT["quick"]
    orders = [order for order, _ in quick["configs"]] + [quick["reference"][0]]
    assert orders == [1] * len(orders), f"quick gait configurations and reference must be linear, got {quick}"


def test_the_quick_gait_solves_few_and_small_steps():
    quick = bench_convergence.GAIT["quick"]
    assert len(quick["inputs"]) <= 2 and len(quick["configs"]) <= 3
    assert max(target for _, target in quick["configs"] + [quick["reference"]]) <= 6000
    assert bench_convergence.DEFAULT in quick["configs"], "the cost ratio needs today's default"


def test_the_quick_cantilever_stops_at_30_cells_and_keeps_three_meshes_for_richardson():
    sizes = bench_convergence.CANTILEVER["quick"]
    assert len(sizes) == 3 and max(cells[0] for cells in sizes) <= 30
