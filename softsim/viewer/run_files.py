"""Reading a simulation run folder (``.pvd`` series of VTU parts) into :class:`~.frames.Frame`\\ s.

Reads both layouts:

- the run-folder contract (COMMON.md, issue 27): parts ``body`` (rest points plus point data
  ``displacement_m``), ``cables``, ``cavities``, ``obstacles``, ``floor``;
- the earlier files: one part, the body, whose points are already deformed (point data
  ``displacement`` then gives the rest positions as points − displacement).

Frames are read lazily, one VTU per part, and kept once read (:class:`PvdRun`).
"""
from __future__ import annotations

import re
import threading
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from .frames import Body, Frame, Polylines, Triangles

#: Parts other than bodies, and the cell data that colours them.
PART_VALUES = {"cables": ("tension_N",), "cavities": ("pressure_Pa",), "obstacles": (), "floor": ()}


def read_pvd(path) -> tuple[list[tuple[float, dict]], str | None]:
    """The frames a ``.pvd`` index lists: ``[(time, {part name: VTU path}), ...]`` in time order,
    and its kind (``"dynamic"``/``"static"`` from a ``softsim: kind=...`` comment or a ``kind``
    attribute; None when it says nothing). Parts are named by their ``name`` attribute, else by
    ``part`` (``"0"`` is the body)."""
    path = Path(path)
    try:
        text = path.read_text()
        root = ET.fromstring(text)
    except (OSError, ET.ParseError) as exc:
        raise ConfigError(f"{path}: not a readable .pvd index ({exc})") from None
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise ConfigError(f"{path}: not a ParaView collection (.pvd)")
    kind = root.get("kind")
    match = re.search(r'softsim:\s*kind="(\w+)"', text)
    if match:
        kind = match.group(1)
    frames: dict[float, dict] = {}
    for d in root.iter("DataSet"):
        try:
            t = float(d.get("timestep", "0"))
        except ValueError:
            raise ConfigError(f"{path}: timestep {d.get('timestep')!r} is not a number") from None
        part = d.get("name") or d.get("part") or "0"
        part = "body" if part == "0" else part
        frames.setdefault(t, {})[part] = path.parent / d.get("file", "")
    return sorted(frames.items()), kind


def _cells(mesh, *types):
    return [block.data for block in mesh.cells if block.type in types]


def _cell_values(mesh, names, types):
    """The first cell array of ``names`` over the blocks of ``types`` (concatenated), or None."""
    for name in names:
        if name in mesh.cell_data:
            blocks = [v for block, v in zip(mesh.cells, mesh.cell_data[name]) if block.type in types]
            if blocks:
                return np.concatenate([np.asarray(b, dtype=float).ravel() for b in blocks])
    return None


def _names(mesh, key) -> list:
    values = mesh.field_data.get(key)
    return [str(v) for v in np.ravel(values)] if values is not None else []


def body_from_mesh(mesh) -> Body:
    """A :class:`Body` from a VTU body part (either layout, see the module docstring)."""
    tets = _cells(mesh, "tetra", "tetra10")
    if not tets:
        raise ConfigError("the body part has no tetra cells")
    points = np.asarray(mesh.points, dtype=float)
    if "displacement_m" in mesh.point_data:
        rest, disp = points, np.asarray(mesh.point_data["displacement_m"], float)
    else:
        disp = np.asarray(mesh.point_data.get("displacement", np.zeros_like(points)), float)
        rest = points - disp
    cell_fields = {name: np.concatenate([np.asarray(v).ravel() for v, block in zip(arrays, mesh.cells)
                                         if block.type in ("tetra", "tetra10")])
                   for name, arrays in mesh.cell_data.items()
                   if np.asarray(arrays[0]).ndim == 1}
    point_fields = {k: np.asarray(v) for k, v in mesh.point_data.items()
                    if k not in ("displacement_m", "displacement")}
    names = _names(mesh, "region_names")
    return Body(rest, disp, np.concatenate(tets)[:, :4], cell_fields, point_fields,
                {k: n for k, n in enumerate(names)})


def cables_from_mesh(mesh) -> Polylines:
    """Cables from a VTU part of line cells (segments) with cell data ``tension_N``."""
    points = np.asarray(mesh.points, float)
    blocks = [b[:, :2] for b in _cells(mesh, "line", "line3")]
    segments = np.concatenate(blocks) if blocks else np.zeros((0, 2), np.int64)
    values = _cell_values(mesh, ("tension_N",), ("line", "line3"))
    return Polylines(points[segments], np.zeros(len(segments)) if values is None else values,
                     _names(mesh, "cable_names"))


def triangles_from_mesh(mesh, value_names=()) -> Triangles:
    """A triangle surface from a VTU part (``triangle`` cells; ``triangle6`` by their corners)."""
    faces = [b[:, :3] for b in _cells(mesh, "triangle", "triangle6")]
    faces = np.concatenate(faces) if faces else np.zeros((0, 3), np.int64)
    return Triangles(mesh.points, faces, _cell_values(mesh, value_names, ("triangle", "triangle6")))


def part_kind(name: str, mesh) -> str:
    """``name`` when it is a known part or a body; for an unnamed part (``part="3"``), what its
    cells say: tets a body, lines the cables, triangles with ``pressure_Pa`` the cavities, other
    triangles obstacles."""
    if name in PART_VALUES or _cells(mesh, "tetra", "tetra10"):
        return name
    if _cells(mesh, "line", "line3"):
        return "cables"
    return "cavities" if "pressure_Pa" in mesh.cell_data else "obstacles"


def frame_from_parts(time: float, parts: dict) -> Frame:
    """A :class:`Frame` from ``{part name: meshio.Mesh}`` (``body``, ``body-2``, ``cables``, ...)."""
    frame = Frame(float(time))
    for name, mesh in parts.items():
        name = part_kind(name, mesh)
        if name == "cables":
            frame.cables = cables_from_mesh(mesh)
        elif name in PART_VALUES:
            setattr(frame, name, triangles_from_mesh(mesh, PART_VALUES[name]))
        else:
            frame.bodies[name] = body_from_mesh(mesh)
    return frame


def _read_vtu(path):
    import meshio

    try:
        return meshio.read(path)
    except FileNotFoundError:
        raise ConfigError(f"{path}: a frame the .pvd index lists is missing") from None
    except Exception as exc:  # meshio raises many types on a bad file
        raise ConfigError(f"{path}: cannot read this VTU frame ({type(exc).__name__}: {exc})") from None


class PvdRun:
    """The frames of one ``.pvd`` series, read on demand (thread-safe) and kept.

    Attributes
    ----------
    name : str
        The series name (the ``.pvd`` file's stem).
    times : list of float
    kind : str or None
        ``"dynamic"``, ``"static"`` or None (unknown).
    """

    def __init__(self, pvd_path):
        self.path = Path(pvd_path)
        self.name = self.path.stem
        self._entries, self.kind = read_pvd(self.path)
        if not self._entries:
            raise ConfigError(f"{self.path}: the series lists no frame")
        self.times = [t for t, _ in self._entries]
        self._frames: dict[int, Frame] = {}
        self._lock = threading.Lock()

    def __len__(self):
        return len(self._entries)

    def frame(self, k: int) -> Frame:
        """Frame ``k`` (0-based)."""
        with self._lock:
            if k not in self._frames:
                t, files = self._entries[k]
                self._frames[k] = frame_from_parts(t, {p: _read_vtu(f) for p, f in files.items()})
            return self._frames[k]


def series_in(run_dir) -> list[Path]:
    """The ``.pvd`` files of a run folder, the longest series first (then by name)."""
    run_dir = Path(run_dir)
    found = sorted(run_dir.glob("*.pvd"))
    sizes = {p: len(read_pvd(p)[0]) for p in found}
    return sorted(found, key=lambda p: (-sizes[p], p.name))
