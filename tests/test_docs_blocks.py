"""Every page of the documentation site keeps the README's promises (``tests/test_readme.py``):
every ```python block runs, every ``softsim`` command line names a real sub-command and only
options it has, and every ``python3 SCRIPT.py`` line names a script that exists with the options
quoted.

A block is run unless the line right above its fence is the visible marker
``<!-- not run: REASON -->`` (e.g. SOFA code), or it is one of the recipe fragments listed in
:data:`RUN_ELSEWHERE` with the test that runs it. Each python block runs as a fresh process in
an empty folder, as for the README.
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from test_readme import (OPTION, fenced_blocks, help_options, run_python_block, script_lines,
                         softsim_command_lines, subcommands)

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "results" not in p.relative_to(DOCS).parts)
NOT_RUN = re.compile(r"<!-- not run: (?P<reason>[^>]*\S)\s*-->\s*$")
MARKER_LIKE = re.compile(r"<!--\s*not[ -]run\b")

#: Recipe blocks that continue the block above them (not runnable alone), with the test that runs
#: their code: (page, first line of the block) -> reason.
RUN_ELSEWHERE = {
    ("recipes/actuator.md", "scene.add(FixedBox(...))"):
        "a fragment using the Piston above; tests/softsim/actuators/test_toy_actuator.py runs the toy",
    ("recipes/step_strategy.md", "scene = Scene(body, gravity=(0, 0, -9.81), linear_solver=JacobiCG())   # every static solve"):
        "a fragment using JacobiCG above; tests/softsim/solver/test_strategy.py runs the strategy",
}


def page_name(path: Path) -> str:
    return path.relative_to(DOCS).as_posix()


def python_blocks():
    """pytest params ``(page, line, code)``, marked skip where the page says so."""
    params = []
    for path in PAGES:
        text = path.read_text(encoding="utf-8")
        lines = text.splitlines()
        for line, code in fenced_blocks(text, "python"):
            name = page_name(path)
            above = lines[line - 2] if line >= 2 else ""
            marker = NOT_RUN.search(above)
            first = code.splitlines()[0] if code.strip() else ""
            marks = []
            if marker:
                marks = [pytest.mark.skip(reason=f"{name}: {marker.group('reason')}")]
            elif (name, first) in RUN_ELSEWHERE:
                marks = [pytest.mark.skip(reason=f"{name}: {RUN_ELSEWHERE[(name, first)]}")]
            params.append(pytest.param(name, line, code, marks=marks, id=f"{name}:{line}"))
    return params


PYTHON_BLOCKS = python_blocks()


def test_the_docs_have_pages_with_python_blocks():
    assert len(PAGES) >= 10, PAGES
    names = {p.values[0] for p in PYTHON_BLOCKS}
    for page in ("getting-started.md", "sofa.md", "tutorials/stl-pneumatic-finger.md",
                 "tutorials/cable-robot-gait.md", "tutorials/log-to-path-following.md"):
        assert page in names, f"docs/{page} has no ```python block"


def test_every_not_run_marker_is_well_formed_and_gives_a_reason():
    bad = []
    for path in PAGES:
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if MARKER_LIKE.search(line) and not NOT_RUN.search(line):
                bad.append(f"docs/{page_name(path)} line {n}: {line.strip()}")
    assert not bad, "malformed skip markers (write <!-- not run: REASON -->):\n" + "\n".join(bad)


def test_the_skip_marker_is_recognised():
    text = "text\n<!-- not run: needs SOFA -->\n```python\nimport Sofa\n```\n"
    line, code = fenced_blocks(text, "python")[0]
    assert NOT_RUN.search(text.splitlines()[line - 2]).group("reason") == "needs SOFA"
    assert NOT_RUN.search("<!-- not run: -->") is None          # a marker must give a reason


def test_the_recipe_exemptions_name_blocks_that_exist():
    for (page, first), _ in RUN_ELSEWHERE.items():
        blocks = fenced_blocks((DOCS / page).read_text(encoding="utf-8"), "python")
        assert any(code.splitlines()[0] == first for _, code in blocks), f"{page}: no block starts {first!r}"


@pytest.mark.parametrize("page, line, code", PYTHON_BLOCKS)
def test_docs_python_block_runs(page, line, code, tmp_path):
    run_python_block(code, tmp_path, f"docs/{page} line {line}")


def test_docs_command_lines_name_real_subcommands_and_options():
    known = subcommands()
    offered = {name: help_options(name) for name in known}
    problems, count = [], 0
    for path in PAGES:
        for line, command in softsim_command_lines(path.read_text(encoding="utf-8")):
            count += 1
            words = command.split()
            name = words[1] if len(words) > 1 else ""
            if name not in known:
                if not (name.isupper() or name.startswith("-") or name == "COMMAND"):
                    problems.append(f"docs/{page_name(path)} line {line}: no sub-command {name!r}")
                continue
            for option in OPTION.findall(command.split(None, 2)[2] if len(words) > 2 else ""):
                if option not in offered[name]:
                    problems.append(f"docs/{page_name(path)} line {line}: softsim {name} has no {option}")
    assert count >= 20, f"too few softsim command lines in the docs: {count}"
    assert not problems, "\n".join(problems)


def test_docs_scripts_exist_with_the_options_quoted():
    lines = [(page_name(p), n, script, rest) for p in PAGES for n, script, rest in script_lines(p.read_text("utf-8"))]
    assert lines, "no `python3 SCRIPT.py` line in the docs' bash blocks"
    missing = [(page, n, s) for page, n, s, _ in lines if not (ROOT / s).is_file()]
    assert not missing, f"the docs run scripts that are not in the repository: {missing}"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    absent = []
    for script in sorted({s for _, _, s, _ in lines}):
        proc = subprocess.run([sys.executable, script, "--help"], cwd=ROOT, env=env, capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 0, f"{script} --help failed:\n{proc.stderr[-2000:]}"
        offered = set(OPTION.findall(proc.stdout))
        absent += [f"docs/{page} line {n}: {s} {o}" for page, n, s, rest in lines if s == script
                   for o in OPTION.findall(rest) if o not in offered]
    assert not absent, "the docs quote script options that the script's --help does not offer:\n" + "\n".join(absent)
