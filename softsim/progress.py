"""Progress display that suits where it goes: tqdm bars on a terminal, plain lines in a log.

On a terminal, :func:`progress_bar` is a tqdm bar. When the stream is not a terminal (a log
file, a pipe, a batch job), redrawn bars would pour cursor codes and carriage returns into the
file (hundreds of kB for one experiment), so it writes one plain line every ``every_percent``
percent instead::

    train-random-1: 25% (250/1000 step, 12.3 s)

:func:`progress_factory` is the same as a factory with tqdm's signature, for the scene-script
protocol of ``softsim run`` (``progress(total=n, desc=...)``).
"""
from __future__ import annotations

import sys
import time

__all__ = ["LineProgress", "progress_bar", "progress_factory", "is_terminal"]


def is_terminal(stream) -> bool:
    """Whether ``stream`` is an interactive terminal."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


class LineProgress:
    """A tqdm-compatible progress object that writes one line every ``every_percent`` %.

    Parameters
    ----------
    total : int or None
        Expected count; ``None``: a line every ``every_count`` updates.
    desc : str
    initial : int
    unit : str
    stream : file-like
        Default ``sys.stderr``.
    every_percent : float
        Line interval in percent of ``total``.
    every_count : int
        Line interval when ``total`` is unknown.
    """

    def __init__(self, total=None, desc="", initial=0, unit="it", stream=None, every_percent=10.0,
                 every_count=100, **_ignored):
        self.total, self.desc, self.n, self.unit = total, desc or "", int(initial), unit
        self.stream = stream if stream is not None else sys.stderr
        self.every_percent, self.every_count = float(every_percent), int(every_count)
        self._t0 = time.perf_counter()
        self._postfix = ""
        self._last_mark = self._mark(self.n)
        self._closed = False

    def _mark(self, n):
        if self.total:
            return int(100.0 * n / self.total // self.every_percent)
        return n // max(1, self.every_count)

    def update(self, n=1):
        self.n += n
        mark = self._mark(self.n)
        if mark > self._last_mark:
            self._last_mark = mark
            self._line()

    def _line(self):
        label = f"{self.desc}: " if self.desc else ""
        elapsed = f"{time.perf_counter() - self._t0:.1f} s"
        if self.total:
            text = f"{label}{100.0 * self.n / self.total:.0f}% ({self.n}/{self.total} {self.unit}, {elapsed})"
        else:
            text = f"{label}{self.n} {self.unit} ({elapsed})"
        if self._postfix:
            text += f" {self._postfix}"
        try:
            print(text, file=self.stream, flush=True)
        except (OSError, ValueError):
            pass

    def set_postfix(self, ordered_dict=None, refresh=True, **values):
        values = {**(ordered_dict or {}), **values}
        self._postfix = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in values.items())

    def set_description(self, desc=None, refresh=True):
        self.desc = desc or ""

    def refresh(self):
        pass

    def close(self):
        self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def progress_bar(total=None, desc="", initial=0, unit="it", enabled=True, position=None, stream=None,
                 every_percent=10.0, **tqdm_options):
    """A tqdm bar on a terminal, a :class:`LineProgress` elsewhere, a disabled bar if not ``enabled``."""
    from tqdm.auto import tqdm

    stream = stream if stream is not None else sys.stderr
    if not enabled:
        return tqdm(total=total, disable=True)
    if not is_terminal(stream):
        return LineProgress(total=total, desc=desc, initial=initial, unit=unit, stream=stream,
                            every_percent=every_percent)
    options = dict(leave=True, dynamic_ncols=True, mininterval=0.5)
    options.update(tqdm_options)
    return tqdm(total=total, initial=initial, desc=desc, unit=unit, position=position, file=stream, **options)


def progress_factory(stream=None, every_percent=10.0):
    """A factory ``progress(total=..., desc=..., **tqdm_options)`` choosing like :func:`progress_bar`."""
    def factory(total=None, desc="", **options):
        options.pop("disable", None)
        return progress_bar(total=total, desc=desc, stream=stream, every_percent=every_percent, **options)
    return factory
