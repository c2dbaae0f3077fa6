"""docs/outputs.md's ```python blocks run as a user pastes them (a fresh python in an empty
folder) and print what the page says they print."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
PAGE = ROOT / "docs" / "outputs.md"
BLOCKS = re.findall(r"^```python[ \t]*\n(.*?)^```", PAGE.read_text(encoding="utf-8"), re.S | re.M)


def test_the_page_has_a_python_block():
    assert BLOCKS


@pytest.mark.parametrize("code", BLOCKS)
def test_python_block_runs_and_prints_its_comments(code, tmp_path):
    (tmp_path / "snippet.py").write_text(code, encoding="utf-8")
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    proc = subprocess.run([sys.executable, "snippet.py"], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    printed = [line for line in proc.stdout.splitlines() if not line.startswith("[Taichi]")]
    prints = [line for line in code.splitlines() if line.startswith("print(")]
    assert len(printed) == len(prints), proc.stdout
    for line, out in zip(prints, printed):      # a print's trailing comment is what it prints
        promised = re.search(r"#\s*(.*)$", line)
        if promised:
            assert out.strip() == promised.group(1).strip(), (line, out)
