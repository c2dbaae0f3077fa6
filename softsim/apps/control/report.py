"""The control table: one row per planner, as Markdown, CSV and JSON.

Columns (mm and degrees; steps 1..K of the executed trajectory against the time-indexed
reference, see :func:`learning.planning.tracking_errors`):

``planner``, ``steps``, ``position_rms_mm``, ``position_max_mm``, ``final_position_mm``,
``cross_track_rms_mm``, ``heading_rms_deg``, ``vs_oracle`` (position RMS / the oracle's),
``prediction_rms_mm``, ``prediction_rms_deg`` (the planner's one-step prediction of each executed
step against the measured state), ``plan_ms`` (median planning time per step) and ``robot_s``
(median simulated step).
"""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

COLUMNS = ("planner", "steps", "position_rms_mm", "position_max_mm", "final_position_mm", "cross_track_rms_mm",
           "heading_rms_deg", "vs_oracle", "prediction_rms_mm", "prediction_rms_deg", "plan_ms", "robot_s")
TITLES = {"planner": "planner", "steps": "steps", "position_rms_mm": "position RMS (mm)",
          "position_max_mm": "position max (mm)", "final_position_mm": "final (mm)",
          "cross_track_rms_mm": "cross-track RMS (mm)", "heading_rms_deg": "heading RMS (°)",
          "vs_oracle": "× oracle", "prediction_rms_mm": "prediction RMS (mm)",
          "prediction_rms_deg": "prediction RMS (°)", "plan_ms": "plan (ms/step)", "robot_s": "robot (s/step)"}
#: Name of the simulator-planned reference run in the table.
ORACLE = "oracle"


def with_oracle_ratio(rows: list) -> list:
    """Add ``vs_oracle`` (position RMS over the oracle's) to each row (None without an oracle row)."""
    oracle = next((r for r in rows if r["planner"] == ORACLE), None)
    ref = None if oracle is None else oracle["position_rms_mm"]
    out = []
    for r in rows:
        ratio = None if not ref else r["position_rms_mm"] / ref
        out.append({**r, "vs_oracle": ratio})
    return out


def table_markdown(rows: list, caption: str = "") -> str:
    """A Markdown table of ``rows`` (floats with 3 significant digits)."""
    lines = [caption, ""] if caption else []
    lines.append("| " + " | ".join(TITLES[c] for c in COLUMNS) + " |")
    lines.append("|" + "|".join("---" if c == "planner" else "---:" for c in COLUMNS) + "|")
    for r in rows:
        lines.append("| " + " | ".join(_md(r.get(c)) for c in COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def table_csv(rows: list) -> str:
    """CSV text with header :data:`COLUMNS`; floats with ``repr``, empty cells for missing values."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(float(r[c])) if isinstance(r[c], float) else r[c])
                    for c in COLUMNS])
    return buf.getvalue()


def write_table(rows: list, out_dir, caption: str = "") -> dict:
    """``control.md`` and ``control.csv`` in ``out_dir`` (atomic); returns their paths."""
    from tiruntime.atomic import atomic_write

    out_dir = Path(out_dir)
    md = atomic_write(out_dir / "control.md", table_markdown(rows, caption))
    cs = atomic_write(out_dir / "control.csv", table_csv(rows))
    return {"md": md, "csv": cs}


def write_json(summary: dict, path) -> Path:
    """``summary`` as indented JSON (atomic; NaN and infinities as null; paths inside the file's
    folder relative to it)."""
    from tiruntime.atomic import atomic_write

    from ...io.paths import relative_to_folder
    summary = relative_to_folder(_finite(summary), Path(path).parent)
    return atomic_write(Path(path), json.dumps(summary, indent=2, sort_keys=False) + "\n")


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _md(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        if not math.isfinite(value):
            return "–"
        return f"{value:.3g}" if abs(value) < 1e4 else f"{value:.3e}"
    return str(value)
