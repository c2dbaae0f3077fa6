"""The README's promises that code can check: every ```python block runs, and every ``softsim``
command line it quotes names a real sub-command and only options that sub-command has.

* Each ```python block runs as a fresh ``python`` process in an empty temporary folder (the
  current directory of a user who pastes it). A file the block names by a bare quoted name
  (``load_mesh("finger.vtk")``) is provided there first when it is a SoftRobots asset shipped
  with softsim (:func:`softsim.assets.softrobots_asset`); every other file it names must exist
  after the run (it is an output the snippet promises to write).
* Command lines come from the ```bash blocks and from inline code spans starting with
  ``softsim `` (the CLI reference table); each option (``--name`` or ``-x``) must appear in that
  sub-command's ``--help``.
"""
import ast
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from softsim.assets import softrobots_asset
from softsim.cli import build_parser, main
from softsim.errors import SoftsimError

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FILE_NAME = re.compile(r"^[\w.-]+\.(vtk|vtu|vtp|pvd|stl|obj|ply|off|msh|json|csv|npz|toml|png|gif|mp4)$")
OPTION = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*|-[a-zA-Z])(?![\w-])")


def fenced_blocks(text: str, language: str) -> list[tuple[int, str]]:
    """``(line number, code)`` of every fenced block of ``language`` in a Markdown text."""
    blocks = []
    for m in re.finditer(rf"^```{language}[ \t]*\n(.*?)^```", text, re.S | re.M):
        blocks.append((text.count("\n", 0, m.start()) + 1, m.group(1)))
    return blocks


def named_files(code: str) -> tuple[set[str], set[str]]:
    """``(bare file names, asset names)`` in a Python snippet's string literals (comments ignored):
    asset names are the arguments of ``softrobots_asset(...)``, bare names all the others."""
    tree = ast.parse(code)
    assets = {a.value for node in ast.walk(tree) if isinstance(node, ast.Call)
              and getattr(node.func, "id", getattr(node.func, "attr", None)) == "softrobots_asset"
              for a in node.args if isinstance(a, ast.Constant) and isinstance(a.value, str)}
    names = {node.value for node in ast.walk(tree) if isinstance(node, ast.Constant)
             and isinstance(node.value, str) and FILE_NAME.match(node.value)}
    return names - assets, assets


def softsim_command_lines(text: str) -> list[tuple[int, str]]:
    """``(line number, command line)`` of every ``softsim ...`` invocation in the bash blocks and
    in inline code spans (Markdown table escapes ``\\|`` undone)."""
    lines = []
    for start, code in fenced_blocks(text, "bash"):
        for i, line in enumerate(code.splitlines()):
            line = line.split(" #")[0] if not line.lstrip().startswith("#") else ""
            for part in re.split(r"&&|\|\||;|\|", line):
                if part.strip().startswith("softsim "):
                    lines.append((start + 1 + i, part.strip()))
    for m in re.finditer(r"`(softsim [^`\n]+)`", text):
        lines.append((text.count("\n", 0, m.start()) + 1, m.group(1).replace("\\|", "|")))
    return lines


def subcommands() -> dict:
    """``{name: sub-parser}`` of the ``softsim`` command line."""
    parser = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return dict(action.choices)


TEXT = README.read_text(encoding="utf-8")
PYTHON_BLOCKS = fenced_blocks(TEXT, "python")
COMMAND_LINES = softsim_command_lines(TEXT)


def test_the_readme_has_python_blocks_and_command_lines():
    assert PYTHON_BLOCKS, "no ```python block found in README.md"
    assert len(COMMAND_LINES) >= 6, f"too few softsim command lines found: {COMMAND_LINES}"


def run_python_block(code, tmp_path, where):
    """Run a ```python block as a script in ``tmp_path`` (the SoftRobots assets it names copied
    there): it must exit 0 and write every other file it names. ``where`` names it in messages."""
    bare, assets = named_files(code)
    for name in assets:
        assert softrobots_asset(name).is_file()
    provided = set()
    for name in bare:
        try:
            shutil.copy(softrobots_asset(name), tmp_path / name)
            provided.add(name)
        except SoftsimError:
            pass  # not an asset: an output of the snippet
    (tmp_path / "snippet.py").write_text(code, encoding="utf-8")
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    proc = subprocess.run([sys.executable, "snippet.py"], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, f"{where}: the ```python block fails:\n{proc.stderr[-3000:]}"
    missing = sorted(n for n in bare - provided if not (tmp_path / n).is_file())
    assert not missing, f"{where}: the block names {missing} but did not write them"


@pytest.mark.parametrize("line, code", PYTHON_BLOCKS, ids=[f"line{n}" for n, _ in PYTHON_BLOCKS])
def test_python_block_runs(line, code, tmp_path):
    run_python_block(code, tmp_path, f"README.md line {line}")


def script_lines(text: str) -> list[tuple[int, str, str]]:
    """``(line number, script path, rest of the line)`` of every ``python3 PATH.py ...`` in the bash blocks."""
    out = []
    for start, code in fenced_blocks(text, "bash"):
        for i, line in enumerate(code.splitlines()):
            for part in re.split(r"&&|\|\||;|\|", line.split(" #")[0]):
                m = re.match(r"\s*python3?\s+(\S+\.py)\b(.*)", part)
                if m:
                    out.append((start + 1 + i, m.group(1), m.group(2)))
    return out


def test_scripts_in_the_bash_blocks_exist_with_the_options_quoted():
    lines = script_lines(TEXT)
    assert lines, "no `python3 SCRIPT.py` line found in the bash blocks"
    missing = [(n, path) for n, path, _ in lines if not (ROOT / path).is_file()]
    assert not missing, f"README.md runs scripts that are not in the repository: {missing}"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    absent = []
    for path in sorted({path for _, path, _ in lines}):
        proc = subprocess.run([sys.executable, path, "--help"], cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 0, f"{path} --help failed:\n{proc.stderr[-2000:]}"
        offered = set(OPTION.findall(proc.stdout))
        absent += [f"line {n}: {path} {o}" for n, p, rest in lines if p == path
                   for o in OPTION.findall(rest) if o not in offered]
    assert not absent, "README.md quotes script options that the script's --help does not offer:\n" + "\n".join(absent)


def test_command_lines_name_real_subcommands():
    known = subcommands()
    unknown = [(n, c) for n, c in COMMAND_LINES
               if c.split()[1] not in known and not c.split()[1].isupper() and not c.split()[1].startswith("-")]
    assert not unknown, f"README.md names sub-commands that do not exist: {unknown} (known: {sorted(known)})"


def test_subcommand_help_is_readable(capsys):
    for name in subcommands():
        with pytest.raises(SystemExit) as exit_:
            main([name, "--help"])
        assert exit_.value.code == 0
        assert name in capsys.readouterr().out


def help_options(name: str) -> set[str]:
    """Every option string that ``softsim NAME --help`` prints."""
    return set(OPTION.findall(subcommands()[name].format_help())) | {"-h", "--help"}


def test_an_option_missing_from_the_help_is_caught():
    """The extraction itself: a table cell and a bash line with one real and one made-up option."""
    text = ("| `softsim mesh IN -o OUT.vtu [--units mm\\|m] [--no-such-option]` | x |\n"
            "```bash\nsoftsim train --data d --out m.npz --passes 3   # a comment --not-this\n```\n")
    lines = softsim_command_lines(text)
    assert [c.split()[1] for _, c in lines] == ["train", "mesh"]
    options = {o for _, c in lines for o in OPTION.findall(c)}
    assert options == {"-o", "--units", "--no-such-option", "--data", "--out", "--passes"}
    assert "--no-such-option" not in help_options("mesh") and "--units" in help_options("mesh")


def test_every_option_the_readme_names_exists():
    known = subcommands()
    offered = {name: help_options(name) for name in known}
    absent = []
    for line, command in COMMAND_LINES:
        name = command.split()[1]
        if name not in known:
            continue
        for option in OPTION.findall(command.split(None, 2)[2] if len(command.split()) > 2 else ""):
            if option not in offered[name]:
                absent.append(f"line {line}: softsim {name} {option}")
    assert not absent, "README.md names options that `softsim COMMAND --help` does not offer:\n" + "\n".join(absent)
