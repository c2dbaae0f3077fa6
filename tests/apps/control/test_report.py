"""softsim.apps.control.report: the control table, its ratio to the oracle and its files."""
import csv
import io
import json
import math

from softsim.apps.control.report import COLUMNS, table_csv, table_markdown, with_oracle_ratio, write_json, write_table


def rows():
    base = {"steps": 10, "position_max_mm": 2.0, "final_position_mm": 1.0, "cross_track_rms_mm": 0.5,
            "heading_rms_deg": 3.0, "prediction_rms_mm": 0.1, "prediction_rms_deg": 0.2, "plan_ms": 5.0,
            "robot_s": 0.3}
    return [{"planner": "oracle", "position_rms_mm": 0.5, **base}, {"planner": "DL", "position_rms_mm": 0.75, **base}]


def test_the_ratio_is_each_planners_position_rms_over_the_oracles():
    ratios = {r["planner"]: r["vs_oracle"] for r in with_oracle_ratio(rows())}
    assert ratios == {"oracle": 1.0, "DL": 1.5}
    assert with_oracle_ratio(rows()[1:])[0]["vs_oracle"] is None     # no oracle, no ratio


def test_markdown_and_csv_carry_every_column(tmp_path):
    table = with_oracle_ratio(rows())
    md = table_markdown(table, "caption")
    assert md.startswith("caption\n\n| planner |") and "| DL | 10 | 0.75 |" in md and "| 1.5 |" in md
    parsed = list(csv.DictReader(io.StringIO(table_csv(table))))
    assert tuple(parsed[0]) == COLUMNS and float(parsed[1]["vs_oracle"]) == 1.5
    paths = write_table(table, tmp_path)
    assert paths["md"].read_text() == table_markdown(table) and paths["csv"].read_text() == table_csv(table)


def test_missing_and_non_finite_values_are_dashes_and_json_nulls(tmp_path):
    table = [{**with_oracle_ratio(rows()[1:])[0], "heading_rms_deg": math.nan}]
    assert table_markdown(table).count("| – |") >= 1
    assert json.loads(write_json({"x": math.inf, "rows": table}, tmp_path / "s.json").read_text())["x"] is None
