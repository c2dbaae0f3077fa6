"""The scenes' key outputs equal the stored references (see cases.py for how to re-baseline)."""
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cases  # noqa: E402

REFERENCES = json.loads((Path(__file__).resolve().parent / "references.json").read_text())


@pytest.mark.parametrize("name", sorted(cases.CASES))
def test_scene_outputs_match_references(name):
    reference = REFERENCES[name]
    rows = cases.compare(reference["values"], cases.CASES[name](), reference["rtol"])
    bad = [f"{k}: reference {r}, now {v} (rel {rel:.2e})" for k, r, v, rel, ok in rows if not ok]
    assert not bad, ("physics changed; if on purpose, re-baseline with "
                     "`python tests/regression/regenerate.py`:\n" + "\n".join(bad))
