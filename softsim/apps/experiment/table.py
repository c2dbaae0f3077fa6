"""Table I of the paper: the error E per test trajectory, state and model, as CSV and Markdown.

A table is a list of rows ``{"trajectory", "steps", "state", <model>: error, ...}`` in the paper's
order (per test trajectory: theta, y1, y2). :func:`write_table` writes ``NAME.csv`` with the
columns :data:`TABLE_COLUMNS` (a model that was not run leaves its cells empty) and ``NAME.md``
with the lowest value of each row in bold, as the paper highlights it.
"""
from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
from learning.names import BASELINE_NAMES, DL_MODELS

MODEL_COLUMNS = (*DL_MODELS, *BASELINE_NAMES)
TABLE_COLUMNS = ("trajectory", "steps", "state") + MODEL_COLUMNS
STATE_ORDER = ("theta", "y1", "y2")
#: The paper's five Matlab baselines (``ridge_rbf`` is ours: DL's own least-squares limit).
PAPER_BASELINES = tuple(b for b in BASELINE_NAMES if b != "ridge_rbf")
MODEL_TITLES = {"DL": "DL model", "DL_rls": "DL (RLS, joint)", "tree": "1) tree", "tree_ensemble": "2) tree ensemble", "gpr": "3) GPR",
                "svr_rbf": "4) SVR Gaussian", "svr_linear": "5) SVR linear", "ridge_rbf": "ridge on RBF"}


def best_model(row) -> str | None:
    """Name of the model with the lowest error in ``row`` (None if none has a value)."""
    values = {m: row[m] for m in MODEL_COLUMNS if row.get(m) is not None and np.isfinite(row[m])}
    return min(values, key=values.get) if values else None


def ratios_to_best(table1, model: str, reference=None) -> list[dict]:
    """Per row of Table I: ``model``'s error over the best reference model's.

    ``reference``: the models to compare with (default: the paper's five baselines that were
    run, :data:`PAPER_BASELINES`). Rows where ``model`` or every reference is
    missing are left out.
    """
    reference = list(PAPER_BASELINES) if reference is None else list(reference)
    out = []
    for row in table1:
        values = {m: row[m] for m in reference if row.get(m) is not None}
        if row.get(model) is None or not values:
            continue
        best = min(values, key=values.get)
        out.append({"trajectory": row["trajectory"], "state": row["state"], "best": best,
                    "ratio": row[model] / values[best] if values[best] > 0 else float("inf")})
    return out


def table_csv(rows) -> str:
    """CSV text with header :data:`TABLE_COLUMNS`; floats with ``repr`` (exact)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(TABLE_COLUMNS)
    for row in rows:
        writer.writerow([_csv_cell(row.get(col)) for col in TABLE_COLUMNS])
    return buf.getvalue()


def table_markdown(rows, caption: str = "", digits: int = 4) -> str:
    """Markdown table, the lowest error of each row in bold; models without any value omitted."""
    models = [m for m in MODEL_COLUMNS if any(row.get(m) is not None for row in rows)]
    lines = []
    if caption:
        lines += [caption, ""]
    lines.append("| Test trajectory | State | " + " | ".join(MODEL_TITLES[m] for m in models) + " |")
    lines.append("|---|---|" + "---:|" * len(models))
    previous = None
    for row in rows:
        best = best_model(row)
        label = "" if row["trajectory"] == previous else f"{row['trajectory']} (steps = {row['steps']})"
        previous = row["trajectory"]
        cells = []
        for m in models:
            value = row.get(m)
            text = "" if value is None else f"{value:.{digits}g}"
            cells.append(f"**{text}**" if m == best else text)
        lines.append(f"| {label} | {_state_symbol(row['state'])} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def read_table_csv(path) -> list[dict]:
    """Read a table written by :func:`write_table` back to rows (empty cells -> None)."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for row in rows:
        parsed = {"trajectory": row["trajectory"], "steps": int(row["steps"]), "state": row["state"]}
        parsed.update({m: (float(row[m]) if row[m] != "" else None) for m in MODEL_COLUMNS})
        out.append(parsed)
    return out


def write_table(rows, out_dir, name: str = "table1", caption: str = "") -> dict:
    """Write ``NAME.csv`` and ``NAME.md`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out / f"{name}.csv", "md": out / f"{name}.md"}
    paths["csv"].write_text(table_csv(rows))
    paths["md"].write_text(table_markdown(rows, caption))
    return paths


def _csv_cell(value):
    if value is None:
        return ""
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return value


def _state_symbol(state):
    return {"theta": "θ", "y1": "y1", "y2": "y2"}.get(state, state)
