"""Table I files: exact CSV round trip, the lowest value of each row in bold."""
import pytest

from softsim.apps.experiment.table import TABLE_COLUMNS, best_model, read_table_csv, table_markdown, write_table

ROWS = [
    {"trajectory": "test-1", "steps": 80, "state": "theta", "DL": 0.03464, "tree": 0.0572, "svr_rbf": 0.0322},
    {"trajectory": "test-1", "steps": 80, "state": "y1", "DL": 0.00597, "tree": 0.0142, "svr_rbf": 0.0051},
    {"trajectory": "test-1", "steps": 80, "state": "y2", "DL": 0.1 / 3, "tree": 0.0131, "svr_rbf": 0.0087},
]


def test_csv_round_trip_is_exact_and_missing_models_are_empty(tmp_path):
    paths = write_table(ROWS, tmp_path)
    assert paths["csv"].read_text().splitlines()[0] == ",".join(TABLE_COLUMNS)
    back = read_table_csv(paths["csv"])
    assert back[2]["DL"] == 0.1 / 3 and back[0]["gpr"] is None and back[0]["steps"] == 80


def test_markdown_bolds_the_lowest_value_of_each_row():
    md = table_markdown(ROWS)
    lines = [line for line in md.splitlines() if line.startswith("| test-1") or line.startswith("|  |")]
    assert "**0.0322**" in lines[0] and "**0.0051**" in lines[1] and "**0.0087**" in lines[2]
    assert all(line.count("**") == 2 for line in lines)
    assert "gpr" not in md.lower()  # models without values are left out of the markdown


@pytest.mark.parametrize("row, best", [({"DL": 1.0, "tree": 2.0}, "DL"), ({"DL": None, "tree": 2.0}, "tree"),
                                       ({"DL": float("nan"), "gpr": 0.5}, "gpr"), ({}, None)])
def test_best_model_ignores_missing_values(row, best):
    assert best_model(row) == best
