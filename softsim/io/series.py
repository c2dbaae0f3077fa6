"""A time series of VTU files with a ParaView ``.pvd`` index.

    series = VTUSeries(out_dir, "cantilever")
    for k in range(n):
        integrator.step()
        series.write(body, time=integrator.time)

writes ``cantilever_000000.vtu``, ``cantilever_000001.vtu``, … and ``cantilever.pvd``. The index is
rewritten (atomically, via a temporary file) after every frame, so an interrupted run still leaves
a valid ``.pvd`` listing the frames written so far.

A new series replaces an earlier one of the same name in the same folder (a rerun, perhaps after
an earlier one was interrupted): it first writes an empty index, then removes the earlier series'
frames, the ``NAME_NNNNNN.vtu`` files its ``.pvd`` lists and those that continue their numbering
unlisted (an interruption between a frame and its index leaves one), so no stale frame of a longer
earlier run lies beside the new index. It removes nothing else: no file the earlier index does not name
after this pattern, no file of another series, nothing when there is no earlier index or it is
not a ``.pvd`` collection.
"""
import re
import xml.etree.ElementTree as ET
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
        Base name of the files. An earlier series of this name in ``out_dir`` is replaced: its
        frames are removed (see the module's docstring).
    """

    def __init__(self, out_dir, name):
        if not name or any(c in name for c in "/\\"):
            raise ValueError(f"series name must be a plain file name, got {name!r}")
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.frames: list[tuple[float, str]] = []
        self._replace_earlier_series()

    @property
    def index_path(self) -> Path:
        return self.out_dir / f"{self.name}.pvd"

    def _frame_name(self, k: int) -> str:
        return f"{self.name}_{k:06d}.vtu"

    def _earlier_frames(self) -> list[str]:
        """The frame files of the series an existing index describes: those it lists that are
        named as this writer names them, and the files that continue their numbering unlisted (a
        frame written but interrupted before its index; the tail of a longer run that an
        interrupted rerun left); [] if there is no index or it is not a ``.pvd`` collection."""
        try:
            root = ET.parse(self.index_path).getroot()
        except (OSError, ET.ParseError):
            return []
        if root.tag != "VTKFile" or root.get("type") != "Collection":
            return []
        pattern = re.compile(re.escape(self.name) + r"_(\d{6})\.vtu")
        listed = [m for m in (pattern.fullmatch(d.get("file") or "") for d in root.iter("DataSet")) if m]
        numbers = {int(m.group(1)) for m in listed}
        unlisted, k = [], max(numbers) + 1 if numbers else 0
        while (self.out_dir / self._frame_name(k)).is_file():
            unlisted.append(self._frame_name(k))
            k += 1
        return sorted({m.group(0) for m in listed} | set(unlisted))

    def _replace_earlier_series(self):
        stale = self._earlier_frames()
        if not stale:
            return  # (no earlier index, or one that lists nothing of this series and nothing follows it)
        self._write_index()  # empty first: at no moment does an index list a removed frame
        for file in stale:
            (self.out_dir / file).unlink(missing_ok=True)

    def write(self, body, time: float, **kwargs) -> Path:
        """Write the body's current state as the next frame at simulated ``time`` (s); keyword
        arguments go to :func:`~softsim.io.vtu.write_vtu`."""
        time = float(time)
        if self.frames and not time > self.frames[-1][0]:
            raise ValueError(f"frame times must increase: {time} after {self.frames[-1][0]}")
        file = self._frame_name(len(self.frames))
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
