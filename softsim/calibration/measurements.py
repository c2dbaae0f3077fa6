"""Marker measurements over a set of actuations: the calibration CSV format.

One row per marker per actuation, millimetres for positions::

    # comment lines start with '#'
    left_cable.tension_N,right_cable.tension_N,marker,x_mm,y_mm,z_mm
    2.0,0.0,m1,-49.812,0.113,21.870
    2.0,0.0,m2,-30.045,14.998,21.532
    ...

- ``marker``: the marker's id (a name the setup knows, or one of a ``--markers`` file);
- ``x_mm, y_mm, z_mm``: its measured position in the model's frame, mm;
- every other column is an actuation ``ACTUATOR.QUANTITY_UNIT``, one of
  ``NAME.shortening_mm`` (a cable pulled by a stroke), ``NAME.tension_N`` (a cable pulled by a
  force), ``NAME.pressure_Pa`` (a cavity inflated to a pressure). Rows with the same actuation
  values form one actuation (one equilibrium); column order is free.

A malformed file is refused with a :class:`MeasurementFileError` naming the line and column.
Marker rest positions (where the markers sit on the unloaded body) come from the setup or from a
markers file ``marker,x_mm,y_mm,z_mm`` (:func:`read_marker_file`).
"""
import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..units import MM

POSITION_COLUMNS = ("x_mm", "y_mm", "z_mm")
#: actuation column suffix -> (actuator method, factor to SI)
ACTUATION_KINDS = {"shortening_mm": ("set_shortening", MM), "tension_N": ("set_tension", 1.0),
                   "pressure_Pa": ("set_pressure", 1.0)}


class MeasurementFileError(ConfigError):
    """A calibration CSV (or markers file) that cannot be read; the message names line and column."""


@dataclass
class Measurements:
    """Measured marker positions over actuations.

    Attributes
    ----------
    actuation_columns : list of str
        ``ACTUATOR.QUANTITY_UNIT`` names, in file order.
    actuations : (a, c) array
        The distinct actuations, in the file's units (mm, N, Pa), in order of first appearance.
    markers : list of str
        Marker ids, in order of first appearance.
    positions : (a, k, 3) array
        Measured positions, m; NaN where a marker was not seen in an actuation.
    source : str
    """

    actuation_columns: list
    actuations: np.ndarray
    markers: list
    positions: np.ndarray
    source: str = ""

    @property
    def observed(self) -> np.ndarray:
        """(a, k) bool: which marker was measured in which actuation."""
        return np.isfinite(self.positions[..., 0])

    @property
    def n_points(self) -> int:
        return int(self.observed.sum())

    def actuation_settings(self, index):
        """[(actuator, method, value SI)] of actuation ``index``."""
        out = []
        for col, value in zip(self.actuation_columns, self.actuations[index]):
            actuator, kind = col.rsplit(".", 1)
            method, factor = ACTUATION_KINDS[kind]
            out.append((actuator, method, float(value) * factor))
        return out

    def write(self, path):
        """Write the CSV (positions in mm, 6 decimals)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="") as f:
            f.write("# softsim calibration measurements: actuation columns ACTUATOR.QUANTITY_UNIT, "
                    "marker positions in mm\n")
            w = csv.writer(f)
            w.writerow(list(self.actuation_columns) + ["marker", *POSITION_COLUMNS])
            for a, act in enumerate(self.actuations):
                for k, name in enumerate(self.markers):
                    if self.observed[a, k]:
                        w.writerow([repr(float(v)) for v in act] + [name] +
                                   [f"{v / MM:.6f}" for v in self.positions[a, k]])


def _number(text, line, column, path):
    try:
        value = float(text)
    except ValueError:
        raise MeasurementFileError(f"{path}: line {line}, column {column!r}: {text!r} is not a number") from None
    if not np.isfinite(value):
        raise MeasurementFileError(f"{path}: line {line}, column {column!r}: {text!r} is not a finite number")
    return value


def _rows(path):
    """(line number, fields) of the non-comment, non-blank lines."""
    path = Path(path)
    if not path.is_file():
        raise MeasurementFileError(f"measurement file {str(path)!r} not found")
    with open(path, newline="") as f:
        for number, fields in enumerate(csv.reader(f), start=1):
            if not fields or all(not x.strip() for x in fields) or fields[0].lstrip().startswith("#"):
                continue
            yield number, [x.strip() for x in fields]


def read_measurements(path, known_markers=None, known_actuators=None) -> Measurements:
    """Read a calibration CSV (module docstring); ``known_markers`` / ``known_actuators``: the
    ids the setup has (a marker or actuator outside them is an error naming its line/column)."""
    rows = _rows(path)
    try:
        line, header = next(rows)
    except StopIteration:
        raise MeasurementFileError(f"{path}: no header line (expected ACTUATOR.QUANTITY_UNIT columns, "
                                   f"marker, {', '.join(POSITION_COLUMNS)})") from None
    missing = [c for c in ("marker", *POSITION_COLUMNS) if c not in header]
    if missing:
        raise MeasurementFileError(f"{path}: line {line}: the header lacks the column(s) {', '.join(missing)}")
    if len(set(header)) != len(header):
        dup = sorted({c for c in header if header.count(c) > 1})
        raise MeasurementFileError(f"{path}: line {line}: duplicate column(s) {', '.join(dup)}")
    act_cols = [c for c in header if c not in ("marker", *POSITION_COLUMNS)]
    for c in act_cols:
        actuator, _, kind = c.rpartition(".")
        if not actuator or kind not in ACTUATION_KINDS:
            raise MeasurementFileError(f"{path}: line {line}, column {c!r}: an actuation column is "
                                       f"ACTUATOR.QUANTITY_UNIT with QUANTITY_UNIT one of {', '.join(ACTUATION_KINDS)}")
        if known_actuators is not None and actuator not in known_actuators:
            raise MeasurementFileError(f"{path}: line {line}, column {c!r}: unknown actuator {actuator!r}; the "
                                       f"setup has {', '.join(sorted(known_actuators))}")
        component = known_actuators.get(actuator) if isinstance(known_actuators, dict) else None
        if component is not None and not callable(getattr(component, ACTUATION_KINDS[kind][0], None)):
            raise MeasurementFileError(f"{path}: line {line}, column {c!r}: actuator {actuator!r} "
                                       f"({type(component).__name__}) has no {kind.rsplit('_', 1)[0]} control")
    if not act_cols:
        raise MeasurementFileError(f"{path}: line {line}: no actuation column (ACTUATOR.QUANTITY_UNIT)")
    index = {c: i for i, c in enumerate(header)}
    actuations, markers, points = {}, {}, {}
    for line, fields in rows:
        if len(fields) != len(header):
            raise MeasurementFileError(f"{path}: line {line}: {len(fields)} fields, the header has {len(header)}")
        act = tuple(_number(fields[index[c]], line, c, path) for c in act_cols)
        name = fields[index["marker"]]
        if not name:
            raise MeasurementFileError(f"{path}: line {line}, column 'marker': empty marker id")
        if known_markers is not None and name not in known_markers:
            raise MeasurementFileError(f"{path}: line {line}, column 'marker': unknown marker {name!r}; the setup "
                                       f"has {', '.join(known_markers)}")
        xyz = [_number(fields[index[c]], line, c, path) * MM for c in POSITION_COLUMNS]
        a = actuations.setdefault(act, len(actuations))
        k = markers.setdefault(name, len(markers))
        if (a, k) in points:
            raise MeasurementFileError(f"{path}: line {line}: marker {name!r} measured twice in the same actuation "
                                       f"(first on line {points[(a, k)][0]})")
        points[(a, k)] = (line, xyz)
    if not points:
        raise MeasurementFileError(f"{path}: no measurement rows after the header")
    positions = np.full((len(actuations), len(markers), 3), np.nan)
    for (a, k), (_, xyz) in points.items():
        positions[a, k] = xyz
    return Measurements(act_cols, np.array(list(actuations), float).reshape(len(actuations), len(act_cols)),
                        list(markers), positions, str(path))


def read_marker_file(path) -> dict:
    """Marker rest positions ``{id: (3,) m}`` from a CSV ``marker,x_mm,y_mm,z_mm``."""
    rows = _rows(path)
    try:
        line, header = next(rows)
    except StopIteration:
        raise MeasurementFileError(f"{path}: no header line (expected marker,x_mm,y_mm,z_mm)") from None
    if header != ["marker", *POSITION_COLUMNS]:
        raise MeasurementFileError(f"{path}: line {line}: the header must be marker,x_mm,y_mm,z_mm, got {','.join(header)}")
    out = {}
    for line, fields in rows:
        if len(fields) != 4:
            raise MeasurementFileError(f"{path}: line {line}: {len(fields)} fields, expected 4")
        if fields[0] in out:
            raise MeasurementFileError(f"{path}: line {line}: marker {fields[0]!r} given twice")
        out[fields[0]] = np.array([_number(v, line, c, path) for v, c in zip(fields[1:], POSITION_COLUMNS)]) * MM
    if not out:
        raise MeasurementFileError(f"{path}: no marker rows")
    return out


def write_marker_file(path, markers: dict):
    """Write marker rest positions ``{id: (3,) m}`` as the CSV :func:`read_marker_file` reads."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["marker", *POSITION_COLUMNS])
        for name, x in markers.items():
            w.writerow([name] + [repr(float(v) / MM) for v in x])
