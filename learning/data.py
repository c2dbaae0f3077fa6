"""Trajectories: inputs u[k] = (l1, l2) and states x[k] = (y1, y2, theta), k = 0..K.

File formats
------------
CSV (``NAME.csv``), header exactly::

    step,l1_mm,l2_mm,y1_mm,y2_mm,theta_deg

(columns may come in any order; extra columns are ignored) followed by K+1 data rows,
``step`` = 0, 1, ..., K (consecutive integers). Row k holds the state
x[k] at the *start* of step k (``y1_mm``, ``y2_mm`` in millimetres, ``theta_deg`` in degrees) and
the input u[k] applied *during* step k (cable shortenings ``l1_mm``, ``l2_mm`` in millimetres).
The LAST row (step K) holds the final state x[K] and has EMPTY ``l1_mm`` and ``l2_mm`` fields;
it is the only row where empty inputs are allowed. Floats are written with :func:`repr` (shortest
string that round-trips), so a write/read round trip is bit-exact.

A JSON sidecar ``NAME.json`` next to ``NAME.csv`` holds the metadata (``source``, ``seed``,
``policy``, ``units`` = ``{"length": "mm", "angle": "deg"}``, ...). It is optional on reading;
if present its ``units`` must be millimetres and degrees.

Ground truth (optional): a file collected through a measurement model (sensor noise,
actuation noise, backlash; see ``softsim.apps.experiment.measurement``) holds what a real robot's
log would hold in the columns above -- the *commanded* inputs and the *measured* states -- and
the simulator's truth in five more columns, in this order after them::

    l1_applied_mm,l2_applied_mm,y1_true_mm,y2_true_mm,theta_true_deg

(the pulls actually applied and the true states; the last row's applied fields are empty).
:func:`read_trajectory` returns the measured view by default and the truth with
``view="truth"``; a file without these columns is its own truth.

NPZ (``NAME.npz``): arrays ``inputs`` (K, 2) mm, ``states`` (K+1, 3) mm/mm/deg and ``metadata``
(a JSON string); loaded with ``allow_pickle=False``.

Any malformed file raises :class:`learning.errors.DataError` naming the file and line.
"""
from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import DataError

CSV_COLUMNS = ("step", "l1_mm", "l2_mm", "y1_mm", "y2_mm", "theta_deg")
#: The CSV header line (without the newline).
CSV_HEADER = ",".join(CSV_COLUMNS)
#: Optional ground-truth columns (applied inputs, true states) after :data:`CSV_COLUMNS`.
TRUTH_COLUMNS = ("l1_applied_mm", "l2_applied_mm", "y1_true_mm", "y2_true_mm", "theta_true_deg")
#: The header of a file with ground truth.
CSV_HEADER_TRUTH = ",".join(CSV_COLUMNS + TRUTH_COLUMNS)
#: The views :func:`read_trajectory` offers.
VIEWS = ("measured", "truth")
INPUT_COLUMNS = ("l1_mm", "l2_mm")
STATE_COLUMNS = ("y1_mm", "y2_mm", "theta_deg")
UNITS = {"length": "mm", "angle": "deg"}

_UNIT_SUFFIXES = ("_m", "_cm", "_um", "_rad", "_in")


def wrap_degrees(angle):
    """Wrap angles in degrees to the half-open interval (-180, 180]."""
    a = np.asarray(angle, dtype=float)
    w = 180.0 - np.mod(180.0 - a, 360.0)
    return float(w) if np.ndim(angle) == 0 else w


@dataclass
class Trajectory:
    """One recorded motion.

    Attributes
    ----------
    inputs : ndarray, shape (K, 2)
        u[k] = (l1, l2) in mm, applied during step k.
    states : ndarray, shape (K+1, 3)
        x[k] = (y1 mm, y2 mm, theta deg) at the start of step k; ``states[K]`` is the final state.
    metadata : dict
        Free-form, JSON-serialisable (source, seed, policy, units, ...).
    """

    inputs: np.ndarray
    states: np.ndarray
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        inputs = np.asarray(self.inputs, dtype=float).reshape(-1, 2) if np.size(self.inputs) == 0 \
            else np.asarray(self.inputs, dtype=float)
        states = np.asarray(self.states, dtype=float)
        if inputs.ndim != 2 or inputs.shape[1] != 2:
            raise DataError(f"trajectory inputs must have shape (K, 2), got {inputs.shape}")
        if states.ndim != 2 or states.shape[1] != 3:
            raise DataError(f"trajectory states must have shape (K+1, 3), got {states.shape}")
        if states.shape[0] != inputs.shape[0] + 1:
            raise DataError(f"trajectory has {inputs.shape[0]} inputs but {states.shape[0]} states; "
                            "expected one more state than inputs")
        for name, arr in (("inputs", inputs), ("states", states)):
            bad = np.argwhere(~np.isfinite(arr))
            if bad.size:
                raise DataError(f"trajectory {name} contain a non-finite value at step {bad[0][0]}")
        self.inputs, self.states = inputs, states
        self.metadata = dict(self.metadata or {})

    @property
    def n_steps(self) -> int:
        """Number of steps K (= number of inputs)."""
        return int(self.inputs.shape[0])

    def pairs(self):
        """Training pairs of the motion dynamics (paper eq 10).

        Returns
        -------
        Z : ndarray, shape (K, 3)
            (l1[k] mm, l2[k] mm, theta[k] deg), theta wrapped to (-180, 180].
        dX : ndarray, shape (K, 3)
            x[k+1] - x[k] (mm, mm, deg), the theta increment wrapped to (-180, 180].
        """
        Z = np.column_stack([self.inputs, wrap_degrees(self.states[:-1, 2])])
        dX = np.diff(self.states, axis=0)
        dX[:, 2] = wrap_degrees(dX[:, 2])
        return Z, dX

    def head(self, n_steps: int) -> "Trajectory":
        """The first ``n_steps`` steps (inputs[:n], states[:n+1]) as a new trajectory."""
        n = int(n_steps)
        return Trajectory(self.inputs[:n].copy(), self.states[:n + 1].copy(), dict(self.metadata))

    def __len__(self):
        return self.n_steps


def _fmt(x) -> str:
    return repr(float(x))


def format_csv_row(step, l1_mm, l2_mm, y1_mm, y2_mm, theta_deg, truth=None) -> str:
    """One CSV data line, exactly as :func:`write_trajectory` writes it (newline included).

    ``l1_mm`` and ``l2_mm`` may be ``None`` for the final row (empty fields). Floats use
    :func:`repr`, so reading the line back gives the same float bits. ``truth``: the five
    ground-truth values ``(l1_applied_mm, l2_applied_mm, y1_true_mm, y2_true_mm,
    theta_true_deg)`` (applied inputs ``None`` in the final row), appended as
    :data:`TRUTH_COLUMNS`.
    """
    line = _format_row(step, l1_mm, l2_mm, y1_mm, y2_mm, theta_deg)
    if truth is None:
        return line
    if len(truth) != len(TRUTH_COLUMNS):
        raise DataError(f"row for step {step}: truth needs {len(TRUTH_COLUMNS)} values, got {len(truth)}")
    extra = _format_row(step, *truth)
    return line[:-1] + extra[extra.index(","):]


def _format_row(step, l1_mm, l2_mm, y1_mm, y2_mm, theta_deg) -> str:
    values = [y1_mm, y2_mm, theta_deg] + ([] if l1_mm is None else [l1_mm, l2_mm])
    if not all(np.isfinite(float(v)) for v in values):
        raise DataError(f"row for step {step} has a non-finite value: {values}")
    if (l1_mm is None) != (l2_mm is None):
        raise DataError(f"row for step {step}: l1_mm and l2_mm must both be given or both be empty")
    if int(step) != step or step < 0:
        raise DataError(f"step must be a non-negative integer, got {step!r}")
    u = ("", "") if l1_mm is None else (_fmt(l1_mm), _fmt(l2_mm))
    return f"{int(step)},{u[0]},{u[1]},{_fmt(y1_mm)},{_fmt(y2_mm)},{_fmt(theta_deg)}\n"


def format_csv(traj: Trajectory, truth: Trajectory | None = None) -> str:
    """The whole CSV text of a trajectory (header and K+1 rows).

    ``truth``: the ground truth of a measured trajectory (same K), written as
    :data:`TRUTH_COLUMNS`.
    """
    if truth is not None and truth.n_steps != traj.n_steps:
        raise DataError(f"truth has {truth.n_steps} steps, the trajectory {traj.n_steps}")
    out = [(CSV_HEADER if truth is None else CSV_HEADER_TRUTH) + "\n"]
    for k in range(traj.n_steps):
        extra = None if truth is None else (*truth.inputs[k], *truth.states[k])
        out.append(format_csv_row(k, traj.inputs[k, 0], traj.inputs[k, 1], *traj.states[k], truth=extra))
    extra = None if truth is None else (None, None, *truth.states[-1])
    out.append(format_csv_row(traj.n_steps, None, None, *traj.states[-1], truth=extra))
    return "".join(out)


def sidecar_path(path) -> Path:
    """``NAME.json`` next to ``NAME.csv``."""
    return Path(path).with_suffix(".json")


def _atomic_write(path: Path, data: bytes):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    from tiruntime.atomic import atomic_write
    atomic_write(path, data)


def _metadata_with_units(metadata: dict) -> dict:
    meta = dict(metadata or {})
    meta.setdefault("units", dict(UNITS))
    return meta


def write_trajectory(traj: Trajectory, path) -> Path:
    """Write ``traj`` to ``path`` (``.csv`` + JSON sidecar, or ``.npz``), atomically.

    Each file is written to a temporary file in the same directory and moved into place with
    :func:`os.replace`, so a reader never sees a half-written file.

    Returns
    -------
    Path
        The path written.
    """
    path = Path(path)
    meta = _metadata_with_units(traj.metadata)
    try:
        meta_text = json.dumps(meta, indent=2, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{path}: metadata is not JSON-serialisable: {exc}") from None
    suffix = path.suffix.lower()
    if suffix == ".csv":
        _atomic_write(sidecar_path(path), (meta_text + "\n").encode())
        _atomic_write(path, format_csv(traj).encode())
    elif suffix == ".npz":
        buf = io.BytesIO()
        np.savez(buf, inputs=traj.inputs, states=traj.states, metadata=np.array(meta_text))
        _atomic_write(path, buf.getvalue())
    else:
        raise DataError(f"{path}: unknown trajectory format {path.suffix!r}; expected .csv or .npz")
    return path


class TrajectoryCSVWriter:
    """Incremental CSV appender for collectors that write one step at a time.

    Produces exactly the bytes of :func:`write_trajectory` once :meth:`finish` is called. Rows are
    flushed after every :meth:`append`, so a crashed collector leaves a readable partial file
    (``read_trajectory(path, partial=True)``).

    Parameters
    ----------
    path : path-like
        The ``.csv`` file. If it does not exist (or is empty) the header is written first;
        otherwise rows are appended (resume).
    metadata : dict, optional
        Written to the JSON sidecar (atomically) when given.
    """

    def __init__(self, path, metadata: dict | None = None):
        self.path = Path(path)
        if metadata is not None:
            meta_text = json.dumps(_metadata_with_units(metadata), indent=2, sort_keys=True)
            _atomic_write(sidecar_path(self.path), (meta_text + "\n").encode())
        new = not self.path.exists() or self.path.stat().st_size == 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "a", newline="")
        if new:
            self._fh.write(CSV_HEADER + "\n")
            self._fh.flush()

    def append(self, step, l1_mm, l2_mm, y1_mm, y2_mm, theta_deg):
        """Write the row of step ``step``: state at its start and the input applied during it."""
        self._fh.write(format_csv_row(step, l1_mm, l2_mm, y1_mm, y2_mm, theta_deg))
        self._fh.flush()

    def finish(self, step, y1_mm, y2_mm, theta_deg):
        """Write the final row (final state, empty inputs) and close the file."""
        self._fh.write(format_csv_row(step, None, None, y1_mm, y2_mm, theta_deg))
        self.close()

    def close(self):
        if not self._fh.closed:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _check_header(path, header):
    names = [h.strip() for h in header]
    for col in CSV_COLUMNS:
        if col not in names:
            stem = col.rsplit("_", 1)[0] if col != "step" else col
            wrong = [n for n in names if n.startswith(stem + "_") and n != col]
            if wrong:
                raise DataError(f"{path}, line 1: column {wrong[0]!r} has the wrong units; "
                                f"expected {col!r} (lengths in mm, angles in degrees)")
            raise DataError(f"{path}, line 1: missing column {col!r}; header must be {CSV_HEADER!r}")
    if len(set(names)) != len(names):
        raise DataError(f"{path}, line 1: duplicate column names in header {names}")
    index = {c: names.index(c) for c in CSV_COLUMNS}
    present = [c for c in TRUTH_COLUMNS if c in names]
    if present and len(present) != len(TRUTH_COLUMNS):
        missing = [c for c in TRUTH_COLUMNS if c not in names]
        raise DataError(f"{path}, line 1: ground-truth columns incomplete: missing {missing}")
    index.update({c: names.index(c) for c in present})
    return index


def _read_sidecar(path) -> dict:
    side = sidecar_path(path)
    if not side.exists():
        return {}
    try:
        meta = json.loads(side.read_text())
    except (OSError, ValueError) as exc:
        raise DataError(f"{side}: unreadable metadata sidecar: {exc}") from None
    if not isinstance(meta, dict):
        raise DataError(f"{side}: metadata sidecar must hold a JSON object")
    _check_units(side, meta)
    return meta


def _check_units(where, meta):
    units = meta.get("units")
    if units is None:
        return
    if not isinstance(units, dict):
        raise DataError(f"{where}: 'units' must be an object like {UNITS}, got {units!r}")
    for key, expected in UNITS.items():
        if key in units and units[key] != expected:
            raise DataError(f"{where}: wrong units: {key} is {units[key]!r}, expected {expected!r}")


def _parse_float(path, lineno, col, text):
    try:
        v = float(text)
    except ValueError:
        raise DataError(f"{path}, line {lineno}: column {col!r} is not a number: {text!r}") from None
    if not np.isfinite(v):
        raise DataError(f"{path}, line {lineno}: column {col!r} is not finite: {text!r}")
    return v


def _read_csv(path: Path, partial: bool, view: str = "measured") -> Trajectory:
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{path}: cannot read: {exc}") from None
    if partial and text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]  # drop a half-written last line
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise DataError(f"{path}: empty file; expected header {CSV_HEADER!r}")
    idx = _check_header(path, rows[0])
    if view == "truth" and TRUTH_COLUMNS[0] in idx:   # the same parsing on the truth columns
        idx = {**idx, **dict(zip(INPUT_COLUMNS + STATE_COLUMNS, (idx[c] for c in TRUTH_COLUMNS)))}
    body = [(i + 2, r) for i, r in enumerate(rows[1:]) if r]
    if not body:
        raise DataError(f"{path}: no data rows after the header")
    n = len(body)
    states = np.empty((n, 3))
    inputs = np.empty((n, 2))
    empty_input = np.zeros(n, bool)
    for j, (lineno, r) in enumerate(body):
        if len(r) != len(rows[0]):
            raise DataError(f"{path}, line {lineno}: {len(r)} fields, expected {len(rows[0])}")
        step_text = r[idx["step"]].strip()
        try:
            step = int(step_text)
        except ValueError:
            raise DataError(f"{path}, line {lineno}: step is not an integer: {step_text!r}") from None
        if step != j:
            raise DataError(f"{path}, line {lineno}: step {step} out of order; expected {j} "
                            "(steps must be 0, 1, 2, ... with no gaps or repeats)")
        for c, col in enumerate(STATE_COLUMNS):
            states[j, c] = _parse_float(path, lineno, col, r[idx[col]].strip())
        u = [r[idx[col]].strip() for col in INPUT_COLUMNS]
        if u[0] == "" and u[1] == "":
            empty_input[j] = True
            inputs[j] = np.nan
        elif u[0] == "" or u[1] == "":
            raise DataError(f"{path}, line {lineno}: only one of l1_mm, l2_mm is empty")
        else:
            for c, col in enumerate(INPUT_COLUMNS):
                inputs[j, c] = _parse_float(path, lineno, col, u[c])
    bad = np.flatnonzero(empty_input[:-1])
    if bad.size:
        raise DataError(f"{path}, line {body[bad[0]][0]}: empty l1_mm/l2_mm; only the last row "
                        "(final state) may have empty inputs")
    if not empty_input[-1] and not partial:
        raise DataError(f"{path}, line {body[-1][0]}: the last row must hold the final state with "
                        "empty l1_mm,l2_mm (file truncated? read with partial=True to accept it)")
    meta = _read_sidecar(path)
    if TRUTH_COLUMNS[0] in idx:
        meta["view"] = view
    return Trajectory(inputs[:-1], states, meta)


def _read_npz(path: Path) -> Trajectory:
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("inputs", "states") if k not in z.files]
            if missing:
                raise DataError(f"{path}: missing array(s) {missing}")
            inputs, states = z["inputs"], z["states"]
            meta_text = str(z["metadata"]) if "metadata" in z.files else "{}"
    except DataError:
        raise
    except (OSError, ValueError) as exc:
        raise DataError(f"{path}: cannot read npz: {exc}") from None
    try:
        meta = json.loads(meta_text)
    except ValueError as exc:
        raise DataError(f"{path}: metadata is not valid JSON: {exc}") from None
    _check_units(path, meta)
    try:
        return Trajectory(inputs, states, meta)
    except DataError as exc:
        raise DataError(f"{path}: {exc}") from None


def read_trajectory(path, partial: bool = False, view: str = "measured") -> Trajectory:
    """Read one trajectory from ``.csv`` (+ optional sidecar) or ``.npz``.

    Parameters
    ----------
    path : path-like
    partial : bool
        Accept a CSV written by an interrupted collector: a half-written last line is dropped
        and, if the last row still has inputs, that input (whose outcome was not recorded) is
        dropped and the row's state is taken as the final state.
    view : {"measured", "truth"}
        Of a CSV with ground-truth columns: the measured record (commanded inputs, measured
        states; the default) or the truth (applied inputs, true states). A file without them is
        its own truth (both views read the same columns). For a file with ground truth
        ``metadata["view"]`` says which view was read.

    Raises
    ------
    DataError
        Missing file or column, non-numeric or non-finite value, step out of order, empty inputs
        before the last row, wrong units; the message names the file and line.
    """
    path = Path(path)
    if view not in VIEWS:
        raise DataError(f"{path}: unknown view {view!r}; expected one of {VIEWS}")
    if not path.exists():
        raise DataError(f"{path}: no such trajectory file")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        traj = _read_csv(path, partial, view)
    elif suffix == ".npz":
        traj = _read_npz(path)
    else:
        raise DataError(f"{path}: unknown trajectory format {path.suffix!r}; expected .csv or .npz")
    return traj


def trajectory_files(paths_or_dirs) -> list[Path]:
    """Expand directories to their ``*.csv`` / ``*.npz`` files (sorted); keep files as given."""
    if isinstance(paths_or_dirs, (str, os.PathLike)):
        paths_or_dirs = [paths_or_dirs]
    files = []
    for p in paths_or_dirs:
        p = Path(p)
        if p.is_dir():
            files.extend(sorted(q for q in p.iterdir()
                                if q.suffix.lower() in (".csv", ".npz") and q.is_file()))
        else:
            files.append(p)
    return files


def read_trajectories(paths_or_dirs, partial: bool = False) -> list[Trajectory]:
    """Read every trajectory named (directories expanded to their sorted ``*.csv``/``*.npz``)."""
    files = trajectory_files(paths_or_dirs)
    if not files:
        raise DataError(f"no trajectory files found in {paths_or_dirs}")
    return [read_trajectory(f, partial=partial) for f in files]


def stack_pairs(trajectories) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate :meth:`Trajectory.pairs` of several trajectories: (Z, dX), each (sum K, 3)."""
    zs, dxs = zip(*(t.pairs() for t in trajectories))
    return np.concatenate(zs), np.concatenate(dxs)
