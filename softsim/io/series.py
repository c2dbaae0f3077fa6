"""A time series of VTU files with a ParaView ``.pvd`` index.

    series = VTUSeries(out_dir, "cantilever")
    for k in range(n):
        integrator.step()
        series.write(body, time=integrator.time)

writes ``cantilever_000000.vtu``, ``cantilever_000001.vtu``, … and ``cantilever.pvd``. The index is
rewritten (atomically, via a temporary file) after every frame, so an interrupted run still leaves
a valid ``.pvd`` listing the frames written so far.
"""
from pathlib import Path
from xml.sax.saxutils import quoteattr

from .atomic import atomic_write
from .vtu import write_vtu


class VTUSeries:
    """Numbered VTU frames plus a ``.pvd`` index.

    Parameters
    ----------
    out_dir : str or Path
        Folder of the frames and the index (created).
    name : str
        Base name of the files.
    """

    def __init__(self, out_dir, name):
        if not name or any(c in name for c in "/\\"):
            raise ValueError(f"series name must be a plain file name, got {name!r}")
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.frames: list[tuple[float, str]] = []

    @property
    def index_path(self) -> Path:
        return self.out_dir / f"{self.name}.pvd"

    def write(self, body, time: float, **kwargs) -> Path:
        """Write the body's current state as the next frame at simulated ``time`` (s); keyword
        arguments go to :func:`~softsim.io.vtu.write_vtu`."""
        time = float(time)
        if self.frames and not time > self.frames[-1][0]:
            raise ValueError(f"frame times must increase: {time} after {self.frames[-1][0]}")
        file = f"{self.name}_{len(self.frames):06d}.vtu"
        path = write_vtu(body, self.out_dir / file, **kwargs)
        self.frames.append((time, file))
        self._write_index()
        return path

    def _write_index(self):
        lines = ['<?xml version="1.0"?>',
                 '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "  <Collection>"]
        lines += [f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f)}/>' for t, f in self.frames]
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write(self.index_path, "\n".join(lines), fsync=False)
