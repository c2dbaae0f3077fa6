"""Re-baseline the regression references: run every case, show old vs new, write
``references.json`` (unless ``--check``). Usage::

    python tests/regression/regenerate.py [--check] [CASE ...]
"""
import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cases  # noqa: E402

REFERENCES = Path(__file__).resolve().parent / "references.json"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only show the differences")
    ap.add_argument("names", nargs="*", choices=[[]] + list(cases.CASES), help="cases (default all)")
    args = ap.parse_args()
    old = json.loads(REFERENCES.read_text()) if REFERENCES.exists() else {}
    new = dict(old)
    changed = False
    for name in args.names or list(cases.CASES):
        values = cases.CASES[name]()
        rtol = cases.TOLERANCES[name]
        print(f"== {name} (rtol {rtol:g})")
        for key, ref, val, rel, ok in cases.compare(old.get(name, {}).get("values", {}), values, rtol):
            flag = "  " if ok else "!!"
            print(f"{flag} {key:28s} old {ref!s:>22s}  new {val!s:>22s}  rel {rel:.2e}")
            changed |= not ok
        new[name] = {"rtol": rtol, "values": values}
    if args.check:
        return 1 if changed else 0
    REFERENCES.write_text(json.dumps(new, indent=2, sort_keys=True) + "\n")
    print(f"wrote {REFERENCES}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
