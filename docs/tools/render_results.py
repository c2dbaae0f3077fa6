"""Markdown tables of the measured figures, made from the JSON files under ``docs/results/``.

The documentation never types a measured figure into a table: the pages hold markers that the
mkdocs hook (``docs/tools/mkdocs_hooks.py``) replaces with this module's output at build time,

    <!-- results: bench_dynamics -->      the table of docs/results/bench/bench_dynamics.json
    <!-- results: benchmarks -->          every file of docs/results/bench/
    <!-- results: paper -->               the paper run's key figures (docs/results/paper/summary.json)
    <!-- results: turns -->               docs/results/turns.json

and ``python docs/tools/render_results.py NAME`` prints the same Markdown (for a README snippet).
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"
BENCH = RESULTS / "bench"
MARKER = re.compile(r"<!-- results: ([\w-]+) -->")


def number(value) -> str:
    """A figure as a table cell: 4 significant digits, integers as they are."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)) and len(value) <= 4 and all(isinstance(v, (int, float)) for v in value):
        return "(" + ", ".join(number(v) for v in value) + ")"
    text = str(value)
    return text.replace("|", "\\|") if len(text) <= 60 else text[:57].replace("|", "\\|") + "…"


def scalar_keys(row: dict) -> tuple:
    return tuple(k for k, v in row.items() if not isinstance(v, dict)
                 and not (isinstance(v, (list, tuple)) and len(v) > 4))


def table(rows: list[dict]) -> str:
    """One Markdown table per group of rows sharing the same columns."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault(scalar_keys(row), []).append(row)
    out = []
    for keys, members in groups.items():
        if not keys:
            continue
        lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
        lines += ["| " + " | ".join(number(r.get(k)) for k in keys) + " |" for r in members]
        out.append("\n".join(lines))
    return "\n\n".join(out)


def provenance(payload: dict, path: Path) -> str:
    load = payload.get("load_average")
    parts = [f"`{path.relative_to(ROOT)}`", f"mode `{payload.get('mode', '?')}`",
             f"run {payload.get('date', 'date not recorded')}", f"on {payload.get('machine', 'machine not recorded')}"]
    if isinstance(load, (int, float)):
        parts.append(f"load {load:.1f}")
    if "command" in payload:
        parts.append(f"command `{payload['command']}`")
    if isinstance(payload.get("wall_s"), (int, float)):
        parts.append(f"{payload['wall_s']:.0f} s")
    return "Source: " + ", ".join(parts) + "."


def benchmark(name: str) -> str:
    path = BENCH / f"{name}.json"
    if not path.is_file():
        raise FileNotFoundError(f"no benchmark results {path.relative_to(ROOT)}: run "
                                f"`python docs/tools/run_benchmarks.py {name}`")
    payload = json.loads(path.read_text())
    return f"{table(payload.get('rows', []))}\n\n{provenance(payload, path)}"


def benchmarks() -> str:
    parts = []
    for path in sorted(BENCH.glob("*.json")):
        parts.append(f"### {path.stem}\n\n{benchmark(path.stem)}")
    return "\n\n".join(parts) if parts else "(no benchmark results under docs/results/bench)"


def minutes(seconds: float) -> str:
    m, s = divmod(float(seconds), 60.0)
    return f"{int(m)} min {s:.0f} s" if m else f"{s:.1f} s"


def paper() -> str:
    path = RESULTS / "paper" / "summary.json"
    d = json.loads(path.read_text())
    v = d.get("versions", {})
    timing = d.get("collection_timing", {})
    lines = ["| stage | wall time |", "|---|---:|"]
    lines += [f"| {stage} | {minutes(s)} |" for stage, s in d.get("wall_s", {}).items()]
    lines.append(f"| **all** | **{minutes(sum(d.get('wall_s', {}).values()))}** |")
    checks = "\n".join(f"- {'✅' if c.get('passed') else '❌'} {c['text']}" for c in d.get("checks", {}).values())
    return (f"{chr(10).join(lines)}\n\n"
            f"Collection: {timing.get('steps_run', 0):,} gait steps, median "
            f"{1e3 * timing.get('median_step_s', float('nan')):.0f} ms a step.\n\n"
            f"The report's checks:\n\n{checks}\n\n"
            f"Source: `{path.relative_to(ROOT)}` (preset `{d.get('name')}`, seed {d.get('seed')}), on "
            f"{v.get('platform', '?')}, {v.get('cpu_count', '?')} cores, Python {v.get('python', '?')}, "
            f"softsim {v.get('softsim', '?')}, taichi {v.get('taichi', '?')}.")


def turns() -> str:
    path = RESULTS / "turns.json"
    d = json.loads(path.read_text())
    rows = [{k: v for k, v in r.items() if k != "phases"} for r in d.get("rows", [])]
    return f"{table(rows)}\n\n{provenance(d, path)}"


def render(name: str) -> str:
    """The Markdown for one marker name."""
    if name == "benchmarks":
        return benchmarks()
    if name == "paper":
        return paper()
    if name == "turns":
        return turns()
    return benchmark(name)


def expand(markdown: str) -> str:
    """Every ``<!-- results: NAME -->`` marker of a page replaced by its table."""
    return MARKER.sub(lambda m: render(m.group(1)), markdown)


if __name__ == "__main__":
    for arg in sys.argv[1:] or ["paper"]:
        print(render(arg))
