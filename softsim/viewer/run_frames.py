"""A run folder's ``.pvd`` series as viewer :class:`~.frames.Frame`\\ s.

The files are read by :mod:`softsim.io.run_folder` (the package's one reader of run folders: the
index, each part's VTU, the item names); this module only turns each frame's
``{part: meshio.Mesh}`` into what the viewer draws, one frame when it is first shown
(:class:`PvdRun`). Parts: ``body`` (``body-2``, ...: rest points plus point data
``displacement_m``), ``cables`` (line cells, ``tension_N``), ``cavities`` (triangles,
``pressure_Pa``), ``obstacles``, ``floor``.

Files written before the run-folder contract (one part, the body, its points already deformed,
point data ``displacement``) read too: rest = points − displacement.
"""
from __future__ import annotations

import threading
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..io.run_folder import indexes_in, read_index
from .frames import Body, Frame, Polylines, Triangles

#: Parts other than bodies, and the cell data that colours them.
PART_VALUES = {"cables": ("tension_N",), "cavities": ("pressure_Pa",), "obstacles": (), "floor": ()}
TET_TYPES, LINE_TYPES, TRIANGLE_TYPES = ("tetra", "tetra10"), ("line", "line3"), ("triangle", "triangle6")


def _cells(mesh, types):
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
    tets = _cells(mesh, TET_TYPES)
    if not tets:
        raise ConfigError("the body part has no tetra cells")
    points = np.asarray(mesh.points, dtype=float)
    if "displacement_m" in mesh.point_data:
        rest, disp = points, np.asarray(mesh.point_data["displacement_m"], float)
    else:   # the earlier layout: deformed points
        disp = np.asarray(mesh.point_data.get("displacement", np.zeros_like(points)), float)
        rest = points - disp
    cell_fields = {name: np.concatenate([np.asarray(v).ravel() for v, block in zip(arrays, mesh.cells)
                                         if block.type in TET_TYPES])
                   for name, arrays in mesh.cell_data.items() if np.asarray(arrays[0]).ndim == 1}
    point_fields = {k: np.asarray(v) for k, v in mesh.point_data.items()
                    if k not in ("displacement_m", "displacement")}
    names = {k: n for k, n in enumerate(_names(mesh, "region_names")) if n}
    return Body(rest, disp, np.concatenate(tets)[:, :4], cell_fields, point_fields, names)


def cables_from_mesh(mesh) -> Polylines:
    """Cables from a VTU part of line cells (segments) with cell data ``tension_N``."""
    points = np.asarray(mesh.points, float)
    blocks = [b[:, :2] for b in _cells(mesh, LINE_TYPES)]
    segments = np.concatenate(blocks) if blocks else np.zeros((0, 2), np.int64)
    values = _cell_values(mesh, ("tension_N",), LINE_TYPES)
    return Polylines(points[segments], np.zeros(len(segments)) if values is None else values,
                     _names(mesh, "cable_names"))


def triangles_from_mesh(mesh, value_names=()) -> Triangles:
    """A triangle surface from a VTU part (``triangle`` cells; ``triangle6`` by their corners)."""
    faces = [b[:, :3] for b in _cells(mesh, TRIANGLE_TYPES)]
    faces = np.concatenate(faces) if faces else np.zeros((0, 3), np.int64)
    return Triangles(mesh.points, faces, _cell_values(mesh, value_names, TRIANGLE_TYPES))


def part_kind(name: str, mesh) -> str:
    """``name`` when it is a known part or a body; for an unnamed part (``part3``), what its
    cells say: tets a body, lines the cables, triangles with ``pressure_Pa`` the cavities, other
    triangles obstacles."""
    if name in PART_VALUES or _cells(mesh, TET_TYPES):
        return name
    if _cells(mesh, LINE_TYPES):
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


class PvdRun:
    """The frames of one ``.pvd`` series, each read when first asked for (thread-safe) and kept.

    Attributes
    ----------
    name : str
        The series name (the ``.pvd`` file's stem).
    times : list of float
    kind : str or None
        ``"dynamic"``, ``"static"``, or None when the index does not say (files of other writers).
    """

    def __init__(self, pvd_path):
        self.path = Path(pvd_path)
        self.name = self.path.stem
        try:
            self.index = read_index(self.path)
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{self.path}: not a readable .pvd series ({exc})") from None
        if not len(self.index):
            raise ConfigError(f"{self.path}: the series lists no frame")
        self.kind = self.index.kind if self.index.declared else None
        self.times = list(self.index.times)
        self._frames: dict[int, Frame] = {}
        self._lock = threading.Lock()

    def __len__(self):
        return len(self.index)

    def frame(self, k: int) -> Frame:
        """Frame ``k`` (0-based)."""
        with self._lock:
            if k not in self._frames:
                try:
                    parts = self.index.read_frame(k)
                except FileNotFoundError as exc:
                    raise ConfigError(f"{self.path}: a frame is missing ({exc})") from None
                except ValueError as exc:
                    raise ConfigError(f"{self.path}: {exc}") from None
                self._frames[k] = frame_from_parts(self.index.times[k], parts)
            return self._frames[k]


def series_in(run_dir, skip_unreadable: bool = False) -> list[Path]:
    """The ``.pvd`` series of a run folder, the longest first (then by name). An index that cannot
    be read is a :class:`ConfigError`, or left out with ``skip_unreadable`` (a folder being
    written)."""
    sizes = {}
    for path in indexes_in(run_dir):
        try:
            sizes[path] = len(read_index(path))
        except (OSError, ValueError) as exc:
            if not skip_unreadable:
                raise ConfigError(f"{path}: not a readable .pvd series ({exc})") from None
    return sorted(sizes, key=lambda p: (-sizes[p], p.name))


class SeriesGroup:
    """Several series of one run drawn together (a multibody scene written one series per body,
    as ``scenes/gripper.py`` does): frame ``k`` holds every series' bodies, named by their series
    (``finger-1``, or ``finger-1/body-2`` for a series' second body), and each other part from the
    first series that has it. The series must share their times."""

    def __init__(self, runs):
        self.runs = list(runs)
        if len({tuple(r.times) for r in self.runs}) != 1:
            raise ConfigError("series drawn together must share their times: "
                              + ", ".join(f"{r.name} ({len(r)} frames)" for r in self.runs))
        first = self.runs[0]
        self.name = " + ".join(r.name for r in self.runs)
        self.kind, self.times, self.path = first.kind, first.times, first.path.parent

    def __len__(self):
        return len(self.times)

    def frame(self, k: int) -> Frame:
        frames = [r.frame(k) for r in self.runs]
        merged = Frame(frames[0].time)
        for run, frame in zip(self.runs, frames):
            for name, body in frame.bodies.items():
                merged.bodies[run.name if name == "body" else f"{run.name}/{name}"] = body
            for part in PART_VALUES:
                if getattr(merged, part) is None:
                    setattr(merged, part, getattr(frame, part))
        return merged


def companions(runs) -> list:
    """Of ``runs`` (the longest first), the first and every other series drawn with it: those
    with the same times and kind whose first body is not the first's at the same rest positions
    (a second condition of the same robot, ``pull_friction`` beside ``pull_fixed-box``, is an
    alternative to show on its own, not a part of the same scene)."""
    first, together = runs[0], [runs[0]]
    rests = [first.frame(0).bodies.get("body")]
    for run in runs[1:]:
        if run.times != first.times or run.kind != first.kind:
            continue
        body = run.frame(0).bodies.get("body")
        if body is None or any(r is not None and r.rest.shape == body.rest.shape and np.allclose(r.rest, body.rest)
                               for r in rests):
            continue
        together.append(run)
        rests.append(body)
    return together
