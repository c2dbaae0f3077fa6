"""Atomic file writes that honour the umask: the one helper every softsim writer uses.

Defined in :mod:`tiruntime.atomic` (shared with :mod:`learning`, which never imports softsim):
a temporary file in the destination folder, flushed, optionally ``fsync``'ed, given the mode a
plain ``open(path, "w")`` would give it (``0o666 & ~umask``), moved into place with
:func:`os.replace`, so a reader sees the old file or the new one, never half of one.
"""
from tiruntime.atomic import atomic_write, atomic_writer, current_umask, default_file_mode, fsync_dir

__all__ = ["atomic_write", "atomic_writer", "current_umask", "default_file_mode", "fsync_dir"]
