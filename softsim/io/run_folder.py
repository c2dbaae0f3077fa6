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
    for index in sorted(folder.glob("*.pvd")):
        times, frames, kind = read_series(index)
        run.series[index.stem], run.times[index.stem], run.kinds[index.stem] = frames, times, kind
    return run


def read_series(index) -> tuple[list, list, str]:
    """One ``.pvd`` index: ``(times, frames, kind)`` as :class:`RunFolder` holds them."""
    from meshio import vtu  # the reader itself: meshio.read() exits the process on a bad file

    index = Path(index)
    text = index.read_text()
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ValueError(f"{index.name} is not a ParaView .pvd index: {exc}") from None
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise ValueError(f"{index.name} is not a ParaView .pvd collection")
    match = _KIND.search(text)
    kind = match.group(1) if match else "dynamic"
    by_time: dict = {}
    for entry in root.iter("DataSet"):
        file = entry.get("file")
        if not file or entry.get("timestep") is None:
            raise ValueError(f"{index.name}: a DataSet without file or timestep")
        part = entry.get("name") or ("body" if entry.get("part", "0") == "0" else f"part{entry.get('part')}")
        target = index.parent / file
        if not target.is_file():
            raise FileNotFoundError(f"{index.name} lists {file}, which is not there")
        try:
            mesh = vtu.read(str(target))
        except Exception as exc:  # meshio's own errors name no file
            raise ValueError(f"{index.name}: cannot read {file}: {exc}") from exc
        by_time.setdefault(float(entry.get("timestep")), {})[part] = _with_names(mesh)
    times = sorted(by_time)
    return times, [by_time[t] for t in times], kind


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
