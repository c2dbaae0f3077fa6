"""Reading a simulation run folder: every ``.pvd`` series it holds, frame by frame, part by part.

    from softsim.io.run_folder import read_run_folder
    run = read_run_folder("out/finger")
    frames = run.series["finger"]              # one dict per frame
    body = frames[-1]["body"]                  # a meshio.Mesh
    deformed = body.points + body.point_data["displacement_m"]
    print(run.kinds["finger"], run.times["finger"][-1], frames[-1]["cables"].cell_data["tension_N"])

The layout (written by :class:`softsim.io.VTUSeries`, described in ``docs/outputs.md``): one
``NAME.pvd`` per series, whose ``<DataSet timestep= part= name= file=>`` entries list one VTU per
part of each frame. Parts: ``body`` (rest points, point data ``displacement_m``, optionally
``velocity_m_per_s`` and ``contact_pressure_Pa``; cell data ``region``, ``von_mises_Pa``,
``piola_norm_Pa``), ``cables`` (line cells, deformed, cell data ``tension_N``, ``shortening_m``,
``length_m``, ``cable_index``), ``cavities`` (wall triangles, deformed, cell data ``pressure_Pa``,
``cavity_index``; field data ``volume_m3``, ``volume_growth_m3``, one per cavity), ``obstacles``
and ``floor`` (triangles, cell data ``obstacle_index``).

Names: on disk a part's item names are field data ``<item>_name:<name>`` = [number] (meshio cannot
read VTK string arrays); this reader adds them to each mesh's ``field_data`` as string arrays
indexed by number: ``region_names`` (indexed by the ``region`` label; ``""`` for a label without a
name), ``cable_names``, ``cavity_names``, ``obstacle_names`` (indexed by ``<item>_index``).

A ``.pvd`` that is not a softsim series still reads (its ``part`` numbers name the parts ``body``
for 0, ``part<P>`` otherwise; its kind is ``"dynamic"``). A folder without any ``.pvd`` (a robot
experiment's run folder: trajectories as CSV) gives a :class:`RunFolder` with no series.

:func:`read_run_folder` reads every frame. To read one frame at a time (a viewer opening a long run
at its first frame, or following a series while it is written), :func:`read_index` parses an index
into a :class:`SeriesIndex` and its :meth:`~SeriesIndex.read_frame` reads frame ``k``.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

_KIND = re.compile(r'<!--\s*softsim:\s*kind="(\w+)"\s*-->')
_NAMED = {"region": "region_names", "cable": "cable_names", "cavity": "cavity_names", "obstacle": "obstacle_names"}


@dataclass
class RunFolder:
    """The series of a run folder.

    Attributes
    ----------
    path : Path
        The folder.
    series : dict
        ``{series name: [frame, ...]}``, each frame ``{part name: meshio.Mesh}`` (``"body"``
        first), in time order.
    times : dict
        ``{series name: [timestep, ...]}``: simulated time in s (dynamic series) or load fraction
        (static ones), one per frame.
    kinds : dict
        ``{series name: "dynamic" | "static"}``.
    """

    path: Path
    series: dict = field(default_factory=dict)
    times: dict = field(default_factory=dict)
    kinds: dict = field(default_factory=dict)

    @property
    def kind(self) -> str | None:
        """The kind every series shares (``"dynamic"`` or ``"static"``), ``"mixed"`` if they
        differ, None without series."""
        kinds = set(self.kinds.values())
        return None if not kinds else kinds.pop() if len(kinds) == 1 else "mixed"


def read_run_folder(path) -> RunFolder:
    """Read every ``*.pvd`` series in the folder ``path`` (not its subfolders; see the module).

    Raises
    ------
    FileNotFoundError
        ``path`` is not a folder, or an index lists a file that is not there.
    ValueError
        An index is not a ParaView collection, or a listed file is not a readable VTU.
    """
    folder = Path(path)
    if not folder.is_dir():
        raise FileNotFoundError(f"run folder {str(folder)!r} not found")
    run = RunFolder(folder)
    for index in indexes_in(folder):
        times, frames, kind = read_series(index)
        run.series[index.stem], run.times[index.stem], run.kinds[index.stem] = frames, times, kind
    return run


def read_series(index) -> tuple[list, list, str]:
    """One ``.pvd`` index: ``(times, frames, kind)`` as :class:`RunFolder` holds them."""
    series = read_index(index)
    return series.times, [series.read_frame(k) for k in range(len(series))], series.kind


@dataclass
class SeriesIndex:
    """What one ``.pvd`` index lists, no frame read yet (:meth:`read_frame` reads one): for a
    viewer that opens a long run at its first frame, or follows a series while it is written.

    Attributes
    ----------
    path : Path
        The ``.pvd`` file.
    times : list of float
        One timestep per frame, increasing.
    files : list of dict
        ``{part name: Path}`` per frame (``"body"`` first when the index lists it first).
    kind : str
        ``"dynamic"`` or ``"static"`` (``"dynamic"`` when the index does not say).
    declared : bool
        Whether the index says its kind (a softsim series does; files of other writers may not).
    """

    path: Path
    times: list
    files: list
    kind: str = "dynamic"
    declared: bool = False

    @property
    def name(self) -> str:
        """The series name (the index's stem)."""
        return self.path.stem

    def __len__(self) -> int:
        return len(self.times)

    def read_frame(self, k: int) -> dict:
        """Frame ``k`` (0-based): ``{part name: meshio.Mesh}`` with the names decoded (see the module).

        Raises
        ------
        FileNotFoundError
            A file the index lists is not there.
        ValueError
            A listed file is not a readable VTU.
        """
        return {part: read_part(file, self.path.name) for part, file in self.files[k].items()}


def read_index(index) -> SeriesIndex:
    """Parse the ``.pvd`` ``index`` (no frame read; see :class:`SeriesIndex`).

    Raises
    ------
    FileNotFoundError
        ``index`` is not there.
    ValueError
        It is not a ParaView collection, or an entry lacks its file or a numeric timestep.
    """
    index = Path(index)
    text = index.read_text()
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ValueError(f"{index.name} is not a ParaView .pvd index: {exc}") from None
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise ValueError(f"{index.name} is not a ParaView .pvd collection")
    match = _KIND.search(text)
    by_time: dict = {}
    for entry in root.iter("DataSet"):
        file = entry.get("file")
        if not file or entry.get("timestep") is None:
            raise ValueError(f"{index.name}: a DataSet without file or timestep")
        try:
            time = float(entry.get("timestep"))
        except ValueError:
            raise ValueError(f"{index.name}: timestep {entry.get('timestep')!r} is not a number") from None
        part = entry.get("name") or ("body" if entry.get("part", "0") == "0" else f"part{entry.get('part')}")
        by_time.setdefault(time, {})[part] = index.parent / file
    times = sorted(by_time)
    return SeriesIndex(index, times, [by_time[t] for t in times], match.group(1) if match else "dynamic",
                       match is not None)


def read_part(path, index_name: str = "the index"):
    """One part's VTU file as a ``meshio.Mesh`` with the names decoded (see the module).

    Raises
    ------
    FileNotFoundError
        ``path`` is not there (``index_name`` lists it).
    ValueError
        It is not a readable VTU.
    """
    from meshio import vtu  # the reader itself: meshio.read() exits the process on a bad file

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{index_name} lists {path.name}, which is not there")
    try:
        mesh = vtu.read(str(path))
    except Exception as exc:  # meshio's own errors name no file
        raise ValueError(f"{index_name}: cannot read {path.name}: {exc}") from exc
    return _with_names(mesh)


def indexes_in(folder) -> list[Path]:
    """The ``.pvd`` indexes of ``folder`` (not its subfolders), sorted by name."""
    return sorted(Path(folder).glob("*.pvd"))


def _with_names(mesh):
    """Add the string arrays ``<item>_names`` decoded from the ``<item>_name:<name>`` field data."""
    for item, key in _NAMED.items():
        prefix = f"{item}_name:"
        numbered = {int(np.ravel(v)[0]): k[len(prefix):] for k, v in mesh.field_data.items() if k.startswith(prefix)}
        if numbered:
            names = [""] * (max(numbered) + 1)
            for number, name in numbered.items():
                names[number] = name
            mesh.field_data[key] = np.array(names, dtype=str)
    return mesh
