"""Command-line conventions shared by every benchmark script (``tests/benchmarks/test_smoke.py``
holds them to it):

* three sizes: ``--smoke`` (a few seconds, tiny problems, one repetition: proves the script still
  runs), ``--quick`` (under a minute on a 2-core laptop) and the full run (no flag);
* ``--json PATH`` writes the results with the envelope ``{"benchmark": NAME, "mode": MODE,
  "rows": [ {...}, ... ], ...}`` (``rows`` is the printed table, one dict per line);
* a table on stdout.
"""
import json
from pathlib import Path

MODES = ("smoke", "quick", "full")


def add_mode_arguments(parser, quick_help="under a minute", smoke_help="a few seconds: tiny sizes, one repetition"):
    """Add the mutually exclusive ``--smoke`` / ``--quick`` flags and ``--json PATH`` to ``parser``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--smoke", action="store_true", help=f"smoke test ({smoke_help})")
    group.add_argument("--quick", action="store_true", help=f"quick run ({quick_help})")
    parser.add_argument("--json", metavar="PATH", type=Path, help="write the results as JSON")
    return parser


def mode_of(args) -> str:
    """``"smoke"``, ``"quick"`` or ``"full"`` from parsed arguments."""
    return "smoke" if args.smoke else "quick" if args.quick else "full"


def write_json(path, benchmark: str, mode: str, rows: list, **extra):
    """Write ``{"benchmark", "mode", "rows", **extra}`` to ``path`` (nothing if ``path`` is None)."""
    if path is None:
        return
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    payload = {"benchmark": benchmark, "mode": mode, "rows": list(rows), **extra}
    Path(path).write_text(json.dumps(payload, indent=1, default=float) + "\n")


def machine() -> dict:
    """Where and when a benchmark ran: UTC date, host, processor, cores, Python, 1-minute load."""
    import datetime
    import os
    import platform
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    return {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "machine": f"{platform.node()}: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                       f"Python {platform.python_version()}", "load_average": load}
