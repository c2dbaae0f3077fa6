"""A time series of VTU frames, one file per part, with a ParaView ``.pvd`` index.

    series = VTUSeries(out_dir, "cube_drop", kind="dynamic")
    for k in range(n):
        integrator.step()
        series.write(scene, time=integrator.time)

writes, per frame, the body ``cube_drop_000000.vtu`` and one file per other part the scene's
components draw (``cube_drop_000000.floor.vtu``, ``.cables.vtu``, ``.cavities.vtu``,
``.obstacles.vtu``; :mod:`softsim.io.parts`), and the index ``cube_drop.pvd``, whose
``<DataSet timestep="T" group="" part="P" name="NAME" file="..."/>`` entries list every file of
every frame (``part`` numbers the parts in the order they first appear, ``body`` is 0; ``name`` is the part's name, which
ParaView shows as the block's name). ``timestep`` is the simulated time in s (``kind="dynamic"``)
or the load fraction (``kind="static"``: 0 … 1, or the increment's load beyond), written as the
shortest float that rounds to the value at 12 significant digits (``0.29``, not
``0.2900000000000002``); the index says which in a comment, ``<!-- softsim: kind="static" -->``.
The layout is the run-folder contract that :func:`softsim.io.run_folder.read_run_folder` reads
(``docs/outputs.md``).

The index is rewritten (atomically, via a temporary file) after every frame, and every frame file
is moved into place whole, so an interrupted run still leaves a valid ``.pvd`` listing the frames
written so far.

A new series replaces an earlier one of the same name in the same folder (a rerun, perhaps after
an earlier one was interrupted): it first writes an empty index, then removes the earlier series'
frames, the ``NAME_NNNNNN.vtu`` / ``NAME_NNNNNN.PART.vtu`` files its ``.pvd`` lists and those that
continue their numbering unlisted (an interruption between a frame and its index leaves one), so no
stale frame of a longer earlier run lies beside the new index. It removes nothing else: no file the
earlier index does not name after this pattern, no file of another series, nothing when there is
no earlier index or it is not a ``.pvd`` collection.
"""
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.sax.saxutils import quoteattr

from .atomic import atomic_write
from .parts import component_pieces, merge_pieces
from .vtu import body_mesh, write_mesh

#: The kinds of series: what ``timestep`` means.
KINDS = ("dynamic", "static")


def clean_time(value: float) -> float:
    """``value`` rounded to 12 significant digits: the float whose ``repr`` is short (0.29 for
    0.2900000000000002), so an index reads as the times a user asked for."""
    return float(f"{float(value):.12g}")


class VTUSeries:
    """Numbered frames (one VTU per part) plus a ``.pvd`` index.

    Parameters
    ----------
    out_dir : str or Path
        Folder of the frames and the index (created).
    name : str
        Base name of the files. An earlier series of this name in ``out_dir`` is replaced: its
        frames are removed (see the module's docstring).
    kind : {"dynamic", "static"}
        What the frame times are: simulated time in s, or the load fraction of a static solve.
    """

    def __init__(self, out_dir, name, kind="dynamic"):
        if not name or any(c in name for c in "/\\"):
            raise ValueError(f"series name must be a plain file name, got {name!r}")
        if kind not in KINDS:
            raise ValueError(f"series kind must be one of {KINDS}, got {kind!r}")
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.kind = kind
        #: ``[(time, [(part, file), ...])]`` of the frames written so far.
        self.frames: list[tuple[float, list[tuple[str, str]]]] = []
        #: ``part="P"`` of each part in the index: the order in which they first appear (body 0).
        self.part_numbers: dict[str, int] = {"body": 0}
        self._replace_earlier_series()

    @property
    def index_path(self) -> Path:
        return self.out_dir / f"{self.name}.pvd"

    def _frame_name(self, k: int, part: str = "body") -> str:
        return f"{self.name}_{k:06d}.vtu" if part == "body" else f"{self.name}_{k:06d}.{part}.vtu"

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
        pattern = re.compile(re.escape(self.name) + r"_(\d{6})(\.[A-Za-z0-9_-]+)?\.vtu")
        listed = [m for m in (pattern.fullmatch(d.get("file") or "") for d in root.iter("DataSet")) if m]
        numbers = {int(m.group(1)) for m in listed}
        unlisted, k = [], max(numbers) + 1 if numbers else 0
        while True:
            found = [p.name for p in self.out_dir.glob(f"{glob_escape(self.name)}_{k:06d}*.vtu")
                     if p.is_file() and pattern.fullmatch(p.name)]
            if not found:
                break
            unlisted += found
            k += 1
        return sorted({m.group(0) for m in listed} | set(unlisted))

    def _replace_earlier_series(self):
        stale = self._earlier_frames()
        if not stale:
            return  # (no earlier index, or one that lists nothing of this series and nothing follows it)
        self._write_index()  # empty first: at no moment does an index list a removed frame
        for file in stale:
            (self.out_dir / file).unlink(missing_ok=True)

    def write(self, source, time: float, velocities=None, stress=True, extra_point_data=None,
              components=None, pieces=None) -> Path:
        """Write the next frame at ``time`` (s for a dynamic series, the load fraction for a static
        one): the body and every part the components draw.

        Parameters
        ----------
        source : Scene or SoftBody
            A scene (its body and its components) or a bare body.
        time : float
            Must be greater than the previous frame's (after rounding to 12 significant digits).
        velocities, stress, extra_point_data
            As :func:`~softsim.io.vtu.write_vtu`.
        components : sequence, optional
            The components to draw (default: the scene's; none for a body).
        pieces : list of :class:`~softsim.io.parts.OutputPiece`, optional
            What the components drew when the body was at its present positions, recorded then
            (a robot's ``info["parts"][phase]``); by default they are asked now.

        Returns
        -------
        Path
            The body's file.
        """
        body = getattr(source, "body", source)
        if components is None:
            components = getattr(source, "components", ())
        time = clean_time(time)
        if self.frames and not time > self.frames[-1][0]:
            raise ValueError(f"frame times must increase: {time!r} after {self.frames[-1][0]!r}")
        k = len(self.frames)
        x = body.positions
        mesh, field_data = body_mesh(body, velocities, stress, extra_point_data, components)
        if pieces is None:
            pieces = component_pieces(components, x)
        parts = {"body": (mesh, field_data), **merge_pieces(pieces)}
        files = []
        for part, (mesh, field_data) in parts.items():
            file = self._frame_name(k, part)
            write_mesh(mesh, self.out_dir / file, field_data)
            files.append((part, file))
            self.part_numbers.setdefault(part, len(self.part_numbers))
        self.frames.append((time, files))
        self._write_index()
        return self.out_dir / files[0][1]

    def _write_index(self):
        lines = ['<?xml version="1.0"?>', f'<!-- softsim: kind="{self.kind}" -->',
                 '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "  <Collection>"]
        for t, files in self.frames:
            lines += [f'    <DataSet timestep="{t!r}" group="" part="{self.part_numbers[part]}" '
                      f'name={quoteattr(part)} file={quoteattr(f)}/>' for part, f in files]
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write(self.index_path, "\n".join(lines), fsync=False)


def glob_escape(text: str) -> str:
    """``text`` with the glob metacharacters escaped."""
    return re.sub(r"([*?\[])", r"[\1]", text)
