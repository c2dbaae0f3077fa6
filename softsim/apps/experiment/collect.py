"""Resumable, incremental collection of gait trajectories.

One trajectory is described by a :class:`TrajectorySpec` (picklable: it travels to worker
processes) and written by :func:`collect_trajectory` into ``OUT/NAME.csv`` + ``OUT/NAME.json`` in
the format of :mod:`learning.data`. While it runs, three files hold the work in progress:

``NAME.csv.part``
    the CSV rows so far, appended in chunks of ``chunk_steps`` rows, each chunk flushed and
    fsync'ed;
``NAME.ckpt``
    an NPZ of plain arrays (loads without pickle) written atomically (temporary file +
    ``os.replace``) after every flushed chunk: the robot's full checkpoint
    (:meth:`get_checkpoint`; for the inchworm its scene's :class:`~softsim.state.SimState` and
    :class:`~softsim.state.Control`), the number of rows and bytes of the part file it belongs
    to, and the fingerprint of the spec.

Running the same collection again (after ``kill -9``, a power cut or a simulator failure)
verifies the fingerprint, truncates the part file to the checkpoint's byte count, restores the
robot, checks that the restored checkpoint **equals** the saved one
(:func:`softsim.state.checkpoint_difference`: states and controls compared as values, bit for
bit) and continues. The checkpoint is the robot's whole state (everything a step reads), so
equal states give equal steps, and the policies are pure functions of (settings, state,
history): the finished file is byte-identical to an uninterrupted run. A checkpoint the robot
cannot restore (written by an older softsim) starts that trajectory afresh, with a warning.
When the last row is written, the JSON sidecar is written atomically and the part file is
renamed to ``NAME.csv`` (the completion marker); the checkpoint is removed.

One process at a time writes a trajectory: ``NAME.lock`` is held with an exclusive
``fcntl.flock`` (and names the writer's pid) from the first check of the files to the last
rename, so a second run that finds a trajectory being written refuses with a clear error instead
of writing the same part file (orphaned workers of a killed run did exactly that). The kernel
releases the lock when the holder dies, even by ``kill -9``; the file is removed when the
trajectory is done.

Row k of the CSV holds the state at the start of step k and the input applied during it; the
robot (a :class:`softsim.apps.robot.Robot`) works in SI units, and the collector drives it through
the one mm/deg adapter, :class:`softsim.apps.robot.MmDegRobot`.

With a measurement model (``TrajectorySpec.measurement``, see
:mod:`softsim.apps.experiment.measurement`) the robot is stepped with the *applied* pulls and the
policy sees the *measured* states; the CSV's standard columns hold the measured record (commanded
inputs, measured states) and the ground-truth columns the applied pulls and true states. The
actuator's state is rebuilt on resume by replaying the commanded inputs on file (checked against
the applied pulls on file, bit for bit); the noise is a pure function of (seeds, step).
"""
from __future__ import annotations

import glob
import hashlib
import io
import json
import os
import socket
import statistics
import time
from concurrent.futures import as_completed
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ... import __version__
from ...errors import ConfigError, SoftsimError
from ...io.atomic import atomic_write, fsync_dir
from ...progress import progress_bar
from ...state import checkpoint_difference
from ..robot import MmDegRobot, RobotStateError
from .config import ON_FAILURE
from .measurement import MeasurementModel
from .policies import POLICIES, make_policy
from .robots import make_robot

PART_SUFFIX = ".csv.part"
CKPT_SUFFIX = ".ckpt"
LOCK_SUFFIX = ".lock"


class CollectionError(SoftsimError, RuntimeError):
    """The simulator (or the policy) failed during a collection; the partial data are kept."""


@dataclass(frozen=True)
class TrajectorySpec:
    """Everything that determines one collected trajectory.

    Attributes
    ----------
    name : str
        File stem: the trajectory is written to ``NAME.csv`` / ``NAME.json``.
    policy : {"random", "map-tracking"}
        Input policy.
    steps : int
        Number of gait steps K (the CSV gets K+1 rows).
    seed : int
        Seed of the policy.
    start_pose : tuple of float
        ``(y1 mm, y2 mm, theta deg)`` at step 0.
    input_low_mm, input_high_mm : float
        Bounds of the cable pulls l1, l2 (mm).
    robot : dict
        The ``[robot]`` settings (``factory``, ``target_tets``, ``mode``, ``params``).
    policy_options : dict
        Extra keyword arguments of the policy (e.g. the map-tracking settings).
    chunk_steps : int
        Rows per flushed chunk and robot checkpoint. Does not change the data.
    on_failure : {"error", "truncate"}
        When the simulator fails at step k > 0: ``"error"`` raises :class:`CollectionError` and
        keeps the partial file; ``"truncate"`` ends the trajectory at step k (x[k] becomes the final
        state) and records ``stopped_early`` (step, input, error) in the sidecar. Both are
        deterministic, so a re-run reproduces them.
    measurement : dict
        Settings of a :class:`~softsim.apps.experiment.measurement.MeasurementModel` (``{}``:
        none; a model with every amplitude zero counts as none and leaves the files unchanged).
    """

    name: str
    policy: str
    steps: int
    seed: int = 0
    start_pose: tuple = (0.0, 0.0, 0.0)
    input_low_mm: float = 0.0
    input_high_mm: float = 30.0
    robot: dict = field(default_factory=lambda: {"factory": "inchworm"})
    policy_options: dict = field(default_factory=dict)
    chunk_steps: int = 50
    on_failure: str = "error"
    measurement: dict = field(default_factory=dict)

    def __post_init__(self):
        if not self.name or any(c in self.name for c in "/\\") or self.name.startswith("."):
            raise ConfigError(f"trajectory name {self.name!r} must be a plain file stem")
        if self.policy not in POLICIES:
            raise ConfigError(f"unknown policy {self.policy!r}; valid policies: {', '.join(POLICIES)}")
        if int(self.steps) != self.steps or self.steps < 1:
            raise ConfigError(f"steps must be a positive integer, got {self.steps!r}")
        if len(self.start_pose) != 3 or not np.all(np.isfinite(np.asarray(self.start_pose, float))):
            raise ConfigError(f"start_pose must be 3 finite numbers (y1 mm, y2 mm, theta deg), got {self.start_pose!r}")
        if not self.input_low_mm < self.input_high_mm:
            raise ConfigError(f"input bounds must satisfy low < high, got [{self.input_low_mm}, {self.input_high_mm}]")
        if int(self.chunk_steps) != self.chunk_steps or self.chunk_steps < 1:
            raise ConfigError(f"chunk_steps must be a positive integer, got {self.chunk_steps!r}")
        if self.on_failure not in ON_FAILURE:
            raise ConfigError(f"on_failure must be one of {', '.join(ON_FAILURE)}, got {self.on_failure!r}")
        object.__setattr__(self, "start_pose", tuple(float(v) for v in self.start_pose))
        model = MeasurementModel.from_dict(self.measurement)
        object.__setattr__(self, "measurement", model.to_dict() if model.enabled else {})

    @property
    def measurement_model(self) -> MeasurementModel:
        """The :class:`MeasurementModel` of this trajectory (all zero: off)."""
        return MeasurementModel.from_dict(self.measurement)

    def data_settings(self) -> dict:
        """The settings that determine the data (all but ``chunk_steps``), JSON-serialisable."""
        d = asdict(self)
        d.pop("chunk_steps")
        if not d["measurement"]:   # no measurement model: the settings (and fingerprint) of before
            d.pop("measurement")
        d["start_pose"] = list(d["start_pose"])
        return d

    def fingerprint(self) -> str:
        """SHA-256 of :meth:`data_settings` (identifies the data a resume must continue)."""
        text = json.dumps(self.data_settings(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def metadata(self) -> dict:
        """The JSON sidecar's content (deterministic: no times, no host names)."""
        d = self.data_settings()
        return {
            "source": "softsim",
            "softsim_version": __version__,
            "name": d.pop("name"),
            "policy": d.pop("policy"),
            "seed": d.pop("seed"),
            "steps": d.pop("steps"),
            "start_pose": dict(zip(("y1_mm", "y2_mm", "theta_deg"), d.pop("start_pose"))),
            "input_bounds_mm": [d.pop("input_low_mm"), d.pop("input_high_mm")],
            **d,
            "fingerprint": self.fingerprint(),
            "units": {"length": "mm", "angle": "deg"},
        }


@dataclass
class CollectionResult:
    """What :func:`collect_trajectory` did.

    Attributes
    ----------
    name : str
    csv_path : Path
    steps : int
        Steps K of the trajectory.
    resumed_from : int
        Step the run started from (0: fresh; K: it was already complete).
    skipped : bool
        The trajectory was already complete; nothing ran.
    wall_s : float
        Wall time of this call (s).
    step_times_s : list of float
        Wall time of each robot step run by this call (s).
    stopped_early : dict or None
        With ``on_failure="truncate"``: where and why the trajectory ended early.
    """

    name: str
    csv_path: Path
    steps: int
    resumed_from: int = 0
    skipped: bool = False
    wall_s: float = 0.0
    step_times_s: list = field(default_factory=list)
    stopped_early: dict | None = None

    @property
    def median_step_s(self) -> float:
        """Median wall time of one robot step (s); NaN if none ran."""
        return statistics.median(self.step_times_s) if self.step_times_s else float("nan")

    def summary(self) -> dict:
        """JSON-serialisable summary (no per-step list)."""
        return {"name": self.name, "csv": str(self.csv_path), "steps": self.steps,
                "resumed_from": self.resumed_from, "skipped": self.skipped, "wall_s": self.wall_s,
                "steps_run": len(self.step_times_s), "median_step_s": self.median_step_s,
                "stopped_early": self.stopped_early}


# ----------------------------------------------------------------------------------------------
def paths_for(spec: TrajectorySpec, out_dir) -> dict:
    """The files of a trajectory: ``csv``, ``json``, ``part``, ``ckpt``, ``lock``."""
    out = Path(out_dir)
    return {"csv": out / f"{spec.name}.csv", "json": out / f"{spec.name}.json",
            "part": out / f"{spec.name}{PART_SUFFIX}", "ckpt": out / f"{spec.name}{CKPT_SUFFIX}",
            "lock": out / f"{spec.name}{LOCK_SUFFIX}"}


def check_existing(specs, out_dirs) -> None:
    """Refuse, before anything is written, trajectories whose files in ``out_dirs`` hold other settings.

    A finished ``NAME.csv`` must have the sidecar fingerprint of its spec, and a partial
    ``NAME.csv.part`` with a readable checkpoint the checkpoint fingerprint.

    Raises
    ------
    ConfigError
        Naming the first trajectory whose files belong to different settings.
    """
    if not isinstance(out_dirs, (list, tuple)):
        out_dirs = [out_dirs] * len(specs)
    for spec, out_dir in zip(specs, out_dirs):
        files = paths_for(spec, out_dir)
        if files["csv"].exists():
            _check_finished(spec, files)
        elif files["part"].exists() and files["ckpt"].exists():
            try:
                with np.load(files["ckpt"], allow_pickle=False) as z:
                    fingerprint = str(z["meta__fingerprint"])
            except (OSError, ValueError, KeyError, EOFError):
                continue  # an unreadable checkpoint restarts that trajectory afresh (with a warning)
            if fingerprint != spec.fingerprint():
                raise ConfigError(f"{files['part']} was collected with different settings; delete it and "
                                  f"{files['ckpt']} or choose another folder")


@contextmanager
def trajectory_lock(path, name):
    """Hold an exclusive ``flock`` on ``path`` (``NAME.lock``) while one trajectory is written.

    The lock file holds ``PID HOST`` of the holder; it is removed (still locked) on release. A
    lock taken on a file that was removed meanwhile is retried on the new file, so two processes
    can never both hold it. Without ``fcntl`` (Windows) this does nothing.

    Raises
    ------
    ConfigError
        Another process holds the lock: ``another softsim process (pid N) is writing NAME; wait
        for it or kill it``.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    path = Path(path)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _lock_holder(fd)
            os.close(fd)
            raise ConfigError(f"another softsim process ({holder}) is writing {name}; wait for it or kill it") from None
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the holder before us removed the file after we opened it: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
        yield
    finally:
        try:
            path.unlink()
        except OSError:
            pass
        os.close(fd)


def _lock_holder(fd) -> str:
    try:
        text = os.pread(fd, 200, 0).decode(errors="replace").split()
    except OSError:
        text = []
    if not text:
        return "pid unknown"
    host = f" on {text[1]}" if len(text) > 1 and text[1] != socket.gethostname() else ""
    return f"pid {text[0]}{host}"


def _remove_stale_temporaries(files):
    """Temporary files of atomic writes interrupted by ``kill -9`` (only while holding the lock)."""
    for key in ("csv", "json", "ckpt"):
        target = files[key]
        for stale in glob.glob(str(target.parent / f".{glob.escape(target.name)}.*.tmp")):
            try:
                os.unlink(stale)
            except OSError:
                pass


def collect_trajectory(spec: TrajectorySpec, out_dir, progress: bool = True,
                       position: int | None = None) -> CollectionResult:
    """Collect (or resume, or skip if complete) one trajectory into ``out_dir``.

    Raises
    ------
    ConfigError
        A finished or partial trajectory of the same name exists with different settings.
    CollectionError
        The simulator failed at some step; the rows up to that step are kept in the part file
        and a re-run resumes from the last checkpoint.
    """
    t0 = time.perf_counter()
    files = paths_for(spec, out_dir)
    files["csv"].parent.mkdir(parents=True, exist_ok=True)
    with trajectory_lock(files["lock"], spec.name):
        _remove_stale_temporaries(files)
        if files["csv"].exists():
            meta = _check_finished(spec, files)
            for key in ("part", "ckpt"):
                files[key].unlink(missing_ok=True)
            steps = int(meta.get("steps", spec.steps))
            return CollectionResult(spec.name, files["csv"], steps, steps, True, time.perf_counter() - t0,
                                    stopped_early=meta.get("stopped_early"))
        return _Collector(spec, files, progress, position).run(t0)


def collect_many(specs, out_dir, executor=None, progress: bool = True) -> list[CollectionResult]:
    """Collect several trajectories, in parallel when ``executor`` is given.

    Every trajectory runs to its end or failure; failures are reported together afterwards.

    Parameters
    ----------
    specs : sequence of TrajectorySpec
    out_dir : path-like or list of path-like
        Output folder (on a file system all workers share), or one folder per spec.
    executor : concurrent.futures.Executor, optional
        From :func:`softsim.apps.experiment.executors.make_executor`; ``None`` runs in this process.

    Returns
    -------
    list of CollectionResult
        In the order of ``specs``.
    """
    specs = list(specs)
    if isinstance(out_dir, (list, tuple)):
        if len(out_dir) != len(specs):
            raise ConfigError(f"got {len(out_dir)} output folders for {len(specs)} trajectories")
        out_dirs = [str(d) for d in out_dir]
    else:
        out_dirs = [str(out_dir)] * len(specs)
    keys = [str(Path(d) / s.name) for d, s in zip(out_dirs, specs)]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"trajectory names must be unique per folder, got {[s.name for s in specs]}")
    if executor is None:
        return [collect_trajectory(s, d, progress) for s, d in zip(specs, out_dirs)]
    single = bool(getattr(executor, "single_threaded", True))
    slots = max(1, int(getattr(executor, "workers", 1) or 1))
    watch_pid = getattr(executor, "watch_pid", None)
    futures = {executor.submit(_collect_task, s, d, progress, i % slots, single, watch_pid): i
               for i, (s, d) in enumerate(zip(specs, out_dirs))}
    results, failures = [None] * len(specs), []
    for fut in as_completed(futures):
        i = futures[fut]
        try:
            results[i] = fut.result()
        except Exception as exc:  # reported together below
            failures.append((specs[i].name, exc))
    if failures:
        lines = "; ".join(f"{name}: {exc}" for name, exc in failures)
        hint = ""
        if any(_is_worker_death(exc) for _, exc in failures):
            hint = (" (a worker process died: killed or out of memory; run the same command again to resume "
                    "from the last checkpoints)")
        raise CollectionError(f"{len(failures)} of {len(specs)} trajectories failed{hint}: {lines}") from failures[0][1]
    return results


def _is_worker_death(exc) -> bool:
    from concurrent.futures.process import BrokenProcessPool

    return isinstance(exc, BrokenProcessPool) or type(exc).__name__ == "KilledWorker"


def _collect_task(spec, out_dir, progress, position, single_threaded, watch_pid=None):
    """Worker entry point (module level, so it pickles by reference).

    ``watch_pid``: the pid of the process that submitted the task when it runs on this machine
    (a Dask LocalCluster): this worker kills itself when that process dies, so that no orphan
    keeps writing (see :func:`softsim.apps.experiment.executors.die_with_parent`).
    """
    if watch_pid is not None:
        from .executors import die_with_parent
        die_with_parent(watch_pid, pdeathsig=False)
    if single_threaded:
        from .threads import limit_threads
        limit_threads()
    return collect_trajectory(spec, out_dir, progress=progress, position=position)


# ----------------------------------------------------------------------------------------------
class _Collector:
    """One run of one trajectory: fresh start or resume, then the step loop."""

    def __init__(self, spec, files, progress, position):
        self.spec, self.files, self.progress, self.position = spec, files, progress, position
        self.inputs = np.zeros((spec.steps, 2))     # commanded (what the policy chose)
        self.states = np.zeros((spec.steps + 1, 3))  # measured (what the policy sees)
        self.model = spec.measurement_model
        self.truth = self.model.enabled               # ground-truth columns in the CSV
        self.applied = self.inputs if not self.truth else np.zeros((spec.steps, 2))
        self.true_states = self.states if not self.truth else np.zeros((spec.steps + 1, 3))
        self.actuator = self.model.actuator(spec.input_low_mm, spec.input_high_mm, spec.seed)

    def run(self, t0) -> CollectionResult:
        spec = self.spec
        robot = MmDegRobot(make_robot(spec.robot))
        self.mesh_info = getattr(robot.robot, "mesh_info", None)  # which mesh the robot runs on (FEM robots)
        policy = make_policy(spec)
        start = self._resume(robot, policy)
        if start is None:
            start = self._fresh(robot)
        step_times = []
        from learning.data import Trajectory

        with open(self.files["part"], "r+b") as fh, _progress_bar(spec, start, self.progress, self.position) as bar:
            fh.seek(0, io.SEEK_END)
            buffer, stopped = [], None
            for k in range(start, spec.steps):
                history = Trajectory(self.inputs[:k], self.states[:k + 1])
                l1, l2 = self._policy_input(policy, k, history)
                a1, a2 = self.actuator.step((l1, l2)) if self.truth else (l1, l2)
                closes_chunk = (k + 1) % spec.chunk_steps == 0
                tic = time.perf_counter()
                try:
                    state = robot.step(a1, a2)
                except RobotStateError as exc:
                    raise CollectionError(f"trajectory {spec.name!r}, step {k}: {exc}") from exc
                except SoftsimError as exc:
                    if spec.on_failure == "truncate" and k > 0:
                        stopped = {"at_step": k, "input_mm": [l1, l2], "error": f"{type(exc).__name__}: {exc}"}
                        if self.truth:
                            stopped["applied_input_mm"] = [float(a1), float(a2)]
                        break
                    self.inputs[k], self.applied[k] = (l1, l2), (a1, a2)
                    buffer.append(self._row(k))
                    self._write(fh, buffer)
                    raise CollectionError(
                        f"trajectory {spec.name!r}: the simulator failed at step {k} with input "
                        f"l1={l1:.4g} mm, l2={l2:.4g} mm ({type(exc).__name__}: {exc}); the {k} steps "
                        f"collected so far are kept in {self.files['part']}; re-running resumes from "
                        f"the last checkpoint") from exc
                step_times.append(time.perf_counter() - tic)
                self.inputs[k], self.applied[k] = (l1, l2), (a1, a2)
                self._observe(k + 1, state)
                buffer.append(self._row(k))
                bar.update(1)
                if closes_chunk:
                    self._write(fh, buffer)
                    self._save_checkpoint(robot, k + 1, fh.tell())
            steps = spec.steps if stopped is None else stopped["at_step"]
            buffer.append(self._row(steps, final=True))
            self._write(fh, buffer)
        self._finish(steps, stopped)
        if stopped is not None:
            _warn(f"trajectory {spec.name!r} stopped early at step {steps} of {spec.steps} "
                  f"(on_failure='truncate'): {stopped['error']}")
        return CollectionResult(spec.name, self.files["csv"], steps, start, False,
                                time.perf_counter() - t0, step_times, stopped)

    # -- measurement --------------------------------------------------------------------------
    def _observe(self, k, true_state):
        """Record the true state x[k] and (with a measurement model) its measurement."""
        self.true_states[k] = true_state
        if self.truth:
            self.states[k] = self.model.sense(true_state, k, self.spec.seed)

    def _row(self, k, final=False) -> str:
        """CSV line of step ``k`` (the final row: ``final``), with ground truth if measured."""
        from learning.data import format_csv_row

        u = (None, None) if final else tuple(self.inputs[k])
        truth = None
        if self.truth:
            truth = ((None, None) if final else tuple(self.applied[k])) + tuple(self.true_states[k])
        return format_csv_row(k, *u, *self.states[k], truth=truth)

    # -- start / resume -----------------------------------------------------------------------
    def _fresh(self, robot) -> int:
        from learning.data import CSV_HEADER, CSV_HEADER_TRUTH

        self._observe(0, robot.reset(*self.spec.start_pose))
        with open(self.files["part"], "wb") as fh:
            self._write(fh, [(CSV_HEADER_TRUTH if self.truth else CSV_HEADER) + "\n"])
            size = fh.tell()
        self._save_checkpoint(robot, 0, size)
        return 0

    def _resume(self, robot, policy) -> int | None:
        """Restore from the checkpoint; the step to continue from, or None for a fresh start."""
        part, ckpt = self.files["part"], self.files["ckpt"]
        if not (part.exists() and ckpt.exists()):
            return None
        try:
            with np.load(ckpt, allow_pickle=False) as z:
                saved = {k: z[k] for k in z.files}
        except (OSError, ValueError) as exc:
            _warn(f"{ckpt}: unreadable checkpoint ({exc}); starting {self.spec.name!r} afresh")
            return None
        fingerprint = str(saved.pop("meta__fingerprint"))
        if fingerprint != self.spec.fingerprint():
            raise ConfigError(
                f"{part} was collected with different settings (fingerprint {fingerprint[:12]} != "
                f"{self.spec.fingerprint()[:12]}); delete {part} and {ckpt} or choose another folder")
        rows, size = int(saved.pop("meta__rows")), int(saved.pop("meta__bytes"))
        if part.stat().st_size < size:
            _warn(f"{part} is shorter than its checkpoint says; starting {self.spec.name!r} afresh")
            return None
        with open(part, "r+b") as fh:  # drop rows written after the last checkpoint
            fh.truncate(size)
            fh.flush()
            os.fsync(fh.fileno())
        state = saved.pop("meta__state")
        robot_ckpt = {k[len("robot__"):]: v for k, v in saved.items() if k.startswith("robot__")}
        self._load_rows(part, rows)
        try:
            robot.set_checkpoint(robot_ckpt)
        except (KeyError, ValueError) as exc:  # e.g. a checkpoint written by an older softsim
            _warn(f"{ckpt}: the robot cannot restore this checkpoint ({exc}); starting {self.spec.name!r} afresh")
            return None
        restored = robot.get_checkpoint()
        if set(restored) != set(robot_ckpt):   # another layout: written by an older softsim (e.g. positional keys)
            _warn(f"{ckpt}: written by another softsim version (entries {sorted(set(robot_ckpt) ^ set(restored))[:4]} "
                  f"differ); starting {self.spec.name!r} afresh")
            return None
        # the resume guarantee: the restored state equals the saved one, value for value
        difference = checkpoint_difference(robot_ckpt, restored)
        if difference is not None:
            raise CollectionError(
                f"trajectory {self.spec.name!r}: the robot does not resume bit-exactly: its restored checkpoint "
                f"differs from the saved one ({difference}), so a resumed file would not equal an uninterrupted "
                f"one; delete {part} and {ckpt} to collect {self.spec.name!r} afresh")
        self._observe(rows, robot.state())
        if not np.array_equal(self.states[rows], state):
            raise CollectionError(f"{ckpt}: the restored robot state {self.states[rows]} differs from the "
                                  f"saved one {state}; the robot checkpoint does not restore exactly")
        return rows

    def _load_rows(self, part, rows):
        """Read the first ``rows`` rows of the part file back into the arrays; rebuild the actuator."""
        from learning.data import CSV_HEADER, CSV_HEADER_TRUTH

        header = (CSV_HEADER_TRUTH if self.truth else CSV_HEADER) + "\n"
        lines = part.read_text().splitlines(keepends=True)
        if not lines or lines[0] != header or len(lines) != rows + 1:
            raise CollectionError(f"{part}: expected the header and {rows} rows, found {len(lines) - 1} rows")
        for k, line in enumerate(lines[1:]):
            fields = line.split(",")
            try:
                values = [float(v) for v in fields[1:]]
                self.inputs[k], self.states[k] = values[:2], values[2:5]
                if self.truth:
                    self.applied[k], self.true_states[k] = values[5:7], values[7:10]
                same = int(fields[0]) == k and self._row(k) == line
            except (ValueError, IndexError):
                same = False
            if not same:
                raise CollectionError(f"{part}, line {k + 2}: not a row this collector wrote: {line!r}")
        if self.truth:   # the actuator's state: replay the commands, which must give the pulls on file
            for k in range(rows):
                if not np.array_equal(self.actuator.step(self.inputs[k]), self.applied[k]):
                    raise CollectionError(f"{part}, line {k + 2}: the applied pulls on file differ from the "
                                          "measurement model's replay of the commanded ones")

    # -- files ----------------------------------------------------------------------------------
    @staticmethod
    def _write(fh, chunks):
        if chunks:
            fh.write("".join(chunks).encode())
            chunks.clear()
        fh.flush()
        os.fsync(fh.fileno())

    def _save_checkpoint(self, robot, rows, size):
        arrays = {f"robot__{k}": np.asarray(v) for k, v in robot.get_checkpoint().items()}
        arrays.update(meta__rows=np.array(rows), meta__bytes=np.array(size),
                      meta__fingerprint=np.array(self.spec.fingerprint()),
                      meta__state=self.states[rows].copy())
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        atomic_write(self.files["ckpt"], buf.getvalue())

    def _finish(self, steps, stopped):
        from learning.data import Trajectory, format_csv, read_trajectory

        files = self.files
        truth = Trajectory(self.applied[:steps], self.true_states[:steps + 1]) if self.truth else None
        expected = format_csv(Trajectory(self.inputs[:steps], self.states[:steps + 1]), truth).encode()
        if files["part"].read_bytes() != expected:  # the incremental file must equal a one-shot write
            raise CollectionError(f"{files['part']}: the incremental file differs from the collected data")
        metadata = self.spec.metadata()
        if getattr(self, "mesh_info", None):
            metadata["mesh"] = self.mesh_info
        if stopped is not None:
            metadata.update(steps=steps, stopped_early=stopped)
        meta = json.dumps(metadata, indent=2, sort_keys=True, allow_nan=False) + "\n"
        atomic_write(files["json"], meta.encode())
        os.replace(files["part"], files["csv"])
        files["ckpt"].unlink(missing_ok=True)
        fsync_dir(files["csv"].parent)
        read_trajectory(files["csv"])  # the finished pair must be readable by learning.data

    def _policy_input(self, policy, k, history):
        try:
            l1, l2 = policy(self.states[k].copy(), history)
            l1, l2 = float(l1), float(l2)
        except (TypeError, ValueError) as exc:
            raise CollectionError(f"trajectory {self.spec.name!r}: the policy failed at step {k}: {exc}") from exc
        lo, hi = self.spec.input_low_mm, self.spec.input_high_mm
        if not (lo <= l1 <= hi and lo <= l2 <= hi):
            raise CollectionError(f"trajectory {self.spec.name!r}: the policy chose l1={l1}, l2={l2} mm at "
                                  f"step {k}, outside [{lo}, {hi}] mm")
        return l1, l2


def _check_finished(spec, files):
    try:
        meta = json.loads(files["json"].read_text())
    except (OSError, ValueError):
        raise ConfigError(f"{files['csv']} exists but its sidecar {files['json']} is missing or unreadable; "
                          "delete the CSV to collect it again") from None
    if meta.get("fingerprint") != spec.fingerprint():
        raise ConfigError(f"{files['csv']} exists with different settings; delete it or choose another folder")
    return meta


def _warn(message):
    import warnings
    warnings.warn(message, RuntimeWarning, stacklevel=3)


def _progress_bar(spec, start, enabled, position):
    return progress_bar(total=spec.steps, initial=start, desc=spec.name, unit="step", enabled=enabled,
                        position=position)
