"""Atomic file writes that honour the umask, the one definition for :mod:`softsim` and :mod:`learning`.

It lives in this neutral package because both import it and neither may import the other
(:mod:`softsim.io.atomic` re-exports it; ``tests/test_layering.py`` enforces the rule).

A file is written to a temporary file in the destination folder (``tempfile.mkstemp``, so two
writers never share a temporary name), flushed, optionally ``fsync``'ed, given the mode a plain
``open(path, "w")`` would give it (``0o666 & ~umask``: ``mkstemp`` creates ``0o600``, which made
data files unreadable to colleagues on a shared file system), and moved into place with
:func:`os.replace`, so a reader sees the old file or the new one, never half of one.
"""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_write", "atomic_writer", "current_umask", "default_file_mode", "fsync_dir"]


def current_umask() -> int:
    """This process's umask (read from ``/proc/self/status`` where possible, without changing it)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # pragma: no cover - platforms without /proc (briefly changes it)
    os.umask(mask)  # pragma: no cover
    return mask  # pragma: no cover


def default_file_mode() -> int:
    """The mode ``open(path, "w")`` gives a new file: ``0o666 & ~umask``."""
    return 0o666 & ~current_umask()


@contextmanager
def atomic_writer(path, fsync: bool = True):
    """Context manager yielding a binary file object; on success the file replaces ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : path-like
        Destination; its folder must exist.
    fsync : bool
        ``fsync`` the data (and the folder entry) before returning.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
            os.fchmod(fh.fileno(), default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    if fsync:
        fsync_dir(path.parent)


def atomic_write(path, data: bytes | str, fsync: bool = True) -> Path:
    """Write ``data`` (bytes, or text as UTF-8) to ``path`` atomically; returns ``path``."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    with atomic_writer(path, fsync=fsync) as fh:
        fh.write(data)
    return Path(path)


def fsync_dir(path) -> None:
    """``fsync`` a folder so that a rename inside it is durable (no-op where unsupported)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - not on all platforms
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)
