"""Playback of a frame sequence: the current frame, play/pause/step, and a clock thread.

:class:`Player` knows nothing of the server: it calls ``on_change(k)`` when the current frame
changes. The frame count may grow (a live run appends frames); with ``follow`` on, a player at the
last frame moves to each new one.
"""
from __future__ import annotations

import threading


class Player:
    """The current frame of ``count()`` frames and whether it plays.

    Parameters
    ----------
    count : callable
        Returns the number of frames now.
    on_change : callable
        ``on_change(k)``, called (outside any lock) when the current frame becomes ``k``.
    fps : float
        Frames per second while playing.
    loop : bool
        Start again at frame 0 after the last one (else stop there).
    """

    def __init__(self, count, on_change, fps: float = 10.0, loop: bool = True):
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps!r}")
        self.count, self.on_change, self.fps, self.loop = count, on_change, float(fps), loop
        self.index = 0
        self.playing = False
        self.follow = True
        self._stop = threading.Event()
        self._thread = None

    def seek(self, k: int) -> int:
        """Make frame ``k`` (clipped to the frames there are) current; returns it."""
        n = self.count()
        k = max(0, min(int(k), n - 1)) if n else 0
        changed = k != self.index
        self.index = k
        if changed:
            self.on_change(k)
        return k

    def step(self, by: int = 1) -> int:
        """Move ``by`` frames (negative: back), wrapping round when looping."""
        n = self.count()
        if not n:
            return 0
        k = self.index + by
        k = k % n if self.loop else k
        return self.seek(k)

    def play(self):
        self.playing = True

    def pause(self):
        self.playing = False

    def tick(self):
        """One clock tick: the next frame when playing (at the end: back to 0 when looping, else
        stop playing)."""
        if not self.playing:
            return
        n = self.count()
        if self.index + 1 >= n and not self.loop:
            self.playing = False
            return
        self.step(1)

    def frame_added(self):
        """A live run appended a frame: follow it when at the previous last frame."""
        n = self.count()
        if self.follow and not self.playing and self.index >= n - 2:
            self.seek(n - 1)

    def start(self):
        """Run :meth:`tick` every 1/fps s in a daemon thread until :meth:`stop`."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="softsim-viewer-clock", daemon=True)
            self._thread.start()

    def _run(self):
        while not self._stop.wait(1.0 / self.fps):
            self.tick()

    def stop(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
