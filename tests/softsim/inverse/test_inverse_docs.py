"""docs/inverse.md: its Python example runs and prints what the page says it prints."""
import contextlib
import io
import re
from pathlib import Path

PAGE = Path(__file__).resolve().parents[3] / "docs" / "inverse.md"


def test_the_docs_example_runs_as_printed():
    text = PAGE.read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    promised = re.search(r"prints `(.*?)`", text).group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, str(PAGE), "exec"), {})
    assert promised in out.getvalue(), out.getvalue()
