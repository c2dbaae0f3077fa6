"""Argument types and output-path checks shared by the sub-commands.

Numeric options are checked when the command line is parsed (argparse ``type=``), so a bad value
is one line on stderr and exit code 2 before anything runs or is written. Output paths are
checked before any work: :func:`check_output_dir` / :func:`check_output_file` create nothing.
"""
from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from .errors import ConfigError

#: Upper bounds of the numeric options (sanity limits; the size estimate guards the rest).
MAX_STEPS = 10**8
MAX_TRAJECTORIES = 10_000
MAX_WORKERS = 1024
MAX_PASSES = 100_000
MAX_SEED = 2**63 - 1


def int_in(low: int, high: int | None = None, what: str = "an integer"):
    """argparse ``type=``: an integer in ``[low, high]`` (``high=None``: no upper bound)."""
    def parse(text):
        try:
            value = int(text, 10)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        if value < low or (high is not None and value > high):
            bound = f">= {low}" if high is None else f"from {low} to {high}"
            raise argparse.ArgumentTypeError(f"must be {what} {bound}, got {text}")
        return value
    parse.__name__ = "int"
    return parse


def positive_float(text):
    """argparse ``type=``: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def scheduler_address(text):
    """argparse ``type=``: a Dask scheduler address ``tcp://host:port`` (or tls://, ws://, ...)."""
    if not text.startswith(("tcp://", "tls://", "inproc://", "ws://", "wss://")) or len(text.split("://", 1)[1]) == 0:
        raise argparse.ArgumentTypeError(f"must be a Dask scheduler address like tcp://host:8786, got {text!r}")
    return text


def _nearest_existing(path: Path) -> Path:
    probe = path
    while not probe.exists() and not probe.is_symlink():
        if probe.parent == probe:
            break
        probe = probe.parent
    return probe


def check_output_dir(path, option: str = "--out") -> Path:
    """Refuse an output folder that cannot be created or written; creates nothing.

    Raises
    ------
    ConfigError
        ``path`` is an existing file, or its nearest existing ancestor is not a writable folder.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {path}: exists and is not a folder")
    _check_ancestor(path, option)
    return path


def check_output_file(path, option: str = "--out") -> Path:
    """Refuse an output file path that is a folder or whose folder cannot be created; creates nothing."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} {path}: is a folder, expected a file name")
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(f"{option} {path}: the file is not writable")
    _check_ancestor(path.parent if str(path.parent) else Path("."), option, of=path)
    return path


def _check_ancestor(folder: Path, option: str, of: Path | None = None):
    target = of if of is not None else folder
    base = _nearest_existing(folder.absolute())
    if not base.is_dir():
        raise ConfigError(f"{option} {target}: cannot be created, {base} is not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ConfigError(f"{option} {target}: cannot be created, {base} is not writable")
    reason = _cannot_create_in(base)
    if reason:
        raise ConfigError(f"{option} {target}: cannot be created in {base}: {reason}")


def _cannot_create_in(folder: Path) -> str | None:
    """The OS's reason why nothing can be created in ``folder`` although its permissions allow it
    (``os.access`` says yes to root everywhere), or None. Only a filesystem of no blocks, a kernel
    pseudo-filesystem such as /proc or /sys (``statvfs``: 0 bytes, so a disk-space check would
    blame the free space), is probed, by creating and at once removing a folder in it; any other
    folder is left untouched (its modification time too)."""
    try:
        if os.statvfs(folder).f_blocks > 0:
            return None
    except (OSError, AttributeError):  # pragma: no cover - not POSIX, or unreadable: the write will say
        return None
    import tempfile
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".softsim-probe-", dir=folder))
    except OSError as exc:
        return exc.strerror or str(exc)
    return None
