"""mkdocs hooks of softsim's documentation (``hooks:`` in ``mkdocs.yml``).

At build time each page's Markdown gets its generated parts:

* ``<!-- results: NAME -->``: a table of measured figures from the JSON under ``docs/results``
  (``docs/tools/render_results.py``);
* ``<!-- softsim-help -->``: ``softsim --help`` and every sub-command's ``--help``, as the installed
  command line prints them (never pasted);
* ``<!-- file: PATH -->``: the repository file PATH in a fenced block (e.g. a configuration preset).
"""
from __future__ import annotations

import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
for path in (ROOT, ROOT / "docs" / "tools"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

from render_results import expand  # noqa: E402

HELP_MARKER = "<!-- softsim-help -->"
FILE_MARKER = re.compile(r"<!-- file: ([\w./-]+) -->")
LANGUAGES = {".toml": "toml", ".py": "python", ".json": "json", ".csv": "text"}


def included_file(match) -> str:
    """The file a ``<!-- file: PATH -->`` marker names, as a fenced block (PATH from the root)."""
    path = (ROOT / match.group(1)).resolve()
    if ROOT not in path.parents or not path.is_file():
        raise FileNotFoundError(f"<!-- file: {match.group(1)} -->: no such file in the repository")
    language = LANGUAGES.get(path.suffix, "text")
    return f"`{match.group(1)}`:\n\n```{language}\n{path.read_text(encoding='utf-8').rstrip()}\n```"


def cli_help() -> str:
    """``softsim --help`` and one section per sub-command with its ``--help`` text."""
    os.environ["COLUMNS"] = "100"                     # argparse wraps at the terminal width
    from softsim.cli import build_parser

    parser = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    parts = [f"### `softsim`\n\n```text\n{parser.format_help().rstrip()}\n```"]
    for name, sub in sorted(action.choices.items()):
        parts.append(f"### `softsim {name}`\n\n```text\n{sub.format_help().rstrip()}\n```")
    return "\n\n".join(parts)


def on_page_markdown(markdown, page, config, files):
    markdown = expand(markdown)
    markdown = FILE_MARKER.sub(included_file, markdown)
    if HELP_MARKER in markdown:
        markdown = markdown.replace(HELP_MARKER, cli_help())
    return markdown
