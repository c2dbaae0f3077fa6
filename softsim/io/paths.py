"""Paths in result files written relative to the folder that holds them, so a committed or copied
run folder names no path of the machine that made it."""
from __future__ import annotations

import os
from pathlib import Path


def relative_to_folder(value, folder):
    """``value`` (nested dicts, lists, tuples, strings) with every string that is an absolute path
    inside ``folder``, or inside the folder that holds it (a stage's folder within a run:
    ``control/`` names the run's ``model.npz`` as ``../model.npz``), rewritten relative to
    ``folder`` (``folder`` itself as ``"."``). Other strings, a user's input file elsewhere for
    one, are kept as they are."""
    root = Path(folder).resolve()
    return _walk(value, root)


def _walk(value, root: Path):
    if isinstance(value, dict):
        return {k: _walk(v, root) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_walk(v, root) for v in value)
    if isinstance(value, str) and value.startswith("/"):
        path = Path(value).resolve()
        if path == root or root.parent in path.parents or path == root.parent:
            return Path(os.path.relpath(path, root)).as_posix()
    return value
