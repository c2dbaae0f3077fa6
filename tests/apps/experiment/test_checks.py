"""The report's checks state DL / best-baseline ratios per row and fail beyond the configured factor."""
import pytest

from softsim.apps.experiment.pipeline import qualitative_checks
from softsim.apps.experiment.table import ratios_to_best


def _rows(dl, dl_rls, gpr, tree, ridge):
    return [{"trajectory": "test-1", "steps": 10, "state": s, "DL": a, "DL_rls": b, "gpr": c, "tree": d,
             "ridge_rbf": e} for s, a, b, c, d, e in zip(("theta", "y1", "y2"), dl, dl_rls, gpr, tree, ridge)]


def test_ratio_is_against_the_best_of_the_paper_baselines_not_ridge():
    rows = _rows([2.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 2.0, 0.5], [4.0, 0.5, 1.0], [0.1, 0.1, 0.1])
    ratios = ratios_to_best(rows, "DL")
    assert [(r["best"], r["ratio"]) for r in ratios] == [("gpr", 2.0), ("tree", 2.0), ("gpr", 2.0)]
    assert [r["ratio"] for r in ratios_to_best(rows, "DL_rls", ["ridge_rbf"])] == pytest.approx([10, 10, 10])


@pytest.mark.parametrize("dl, passed", [([1.1, 1.0, 1.2], True), ([1.1, 1.0, 1.21], False), ([65.0, 1.0, 1.0], False)])
def test_the_dl_check_fails_when_one_row_exceeds_the_factor(dl, passed):
    rows = _rows(dl, [1.0] * 3, [1.0] * 3, [3.0] * 3, [1.0] * 3)
    checks = qualitative_checks({}, {"clean": rows, "realistic": rows}, {"train": []}, dl_factor=1.2, ridge_factor=2.0)
    assert checks["dl_clean"]["passed"] is passed and checks["dl_realistic"]["passed"] is passed
    assert checks["dl_clean"]["worst_ratio"] == pytest.approx(max(dl))
    assert "limit 1.2x" in checks["dl_clean"]["text"] and f"{max(dl):.3g}x" in checks["dl_clean"]["text"]
    assert checks["dl_rls_vs_ridge_clean"]["passed"] and "dl_rls_vs_ridge_realistic" not in checks


def test_the_improved_dl_check_against_ridge_fails_beyond_its_factor():
    rows = _rows([1.0] * 3, [2.5, 1.0, 1.0], [1.0] * 3, [1.0] * 3, [1.0] * 3)
    check = qualitative_checks({}, rows, {"train": []}, ridge_factor=2.0)["dl_rls_vs_ridge_clean"]
    assert not check["passed"] and check["rows_within"] == 2 and check["rows"] == 3
