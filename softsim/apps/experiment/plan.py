"""Which trajectories an experiment collects, with which seeds: the plan derived from a config.

Seeds are derived from ``[experiment] seed`` = s so that every trajectory has its own stream
and adding trajectories never changes the existing ones:

========================  ====================  =================
trajectory                name                  seed
========================  ====================  =================
i-th random training      ``train-random-i``    s + i       (i = 1, 2, ...)
i-th map-tracking train.  ``train-map-i``       s + 100 + i
j-th test (random input)  ``test-j``            s + 1000 + j
========================  ====================  =================
"""
from __future__ import annotations

import os
from pathlib import Path

from .collect import TrajectorySpec
from .config import ExperimentConfig
from .robots import RELATIVE_STEP_TIME, WORKER_MEMORY_BYTES


def robot_settings(config: ExperimentConfig) -> dict:
    """The ``[robot]`` table as the plain dict the robot factories take."""
    r = config.robot
    return {"factory": r.factory, "target_tets": r.target_tets, "mode": r.mode, "params": dict(r.params)}


def lattice_settings(config: ExperimentConfig) -> dict:
    """Keyword arguments of :class:`learning.rbf.RBFLattice` from ``[learning]``."""
    le = config.learning
    return {"low": le.lattice_low, "high": le.lattice_high, "spacing": le.lattice_spacing,
            "width": le.eta if le.eta > 0 else None}


def coverage_lattice_settings(config: ExperimentConfig) -> dict:
    """The lattice of the excitation maps and of the map-tracking policy (``coverage_lattice_spacing``)."""
    le = config.learning
    return {"low": le.lattice_low, "high": le.lattice_high, "spacing": le.coverage_lattice_spacing, "width": None}


def coverage_lattice(config: ExperimentConfig):
    """:class:`learning.rbf.RBFLattice` of :func:`coverage_lattice_settings`."""
    from learning.rbf import RBFLattice

    return RBFLattice(**coverage_lattice_settings(config))


def trajectory_plan(config: ExperimentConfig) -> dict:
    """``{"train": [TrajectorySpec, ...], "test": [TrajectorySpec, ...]}`` for ``config``."""
    c, seed = config.collection, config.experiment.seed
    common = dict(start_pose=tuple(c.start_pose), input_low_mm=c.input_low_mm, input_high_mm=c.input_high_mm,
                  robot=robot_settings(config), chunk_steps=c.chunk_steps, on_failure=c.on_failure,
                  measurement=config.measurement.model_settings())
    map_options = {"lattice": coverage_lattice_settings(config), **c.map_tracking}
    train = [TrajectorySpec(f"train-random-{i}", "random", c.train_steps, seed + i, **common)
             for i in range(1, c.train_random + 1)]
    train += [TrajectorySpec(f"train-map-{i}", "map-tracking", c.train_steps, seed + 100 + i,
                             policy_options=map_options, **common)
              for i in range(1, c.train_map_tracking + 1)]
    test = [TrajectorySpec(f"test-{j}", "random", steps, seed + 1000 + j, **common)
            for j, steps in enumerate(c.test_steps, start=1)]
    return {"train": train, "test": test}


# ----------------------------------------------------------------------------------------------
#: Wall time of one gait step of one worker (s): the FEM inchworm at 3,000 target tets (measured
#: 145 ms: the paper preset's 40,489 steps took 2,935 s on 2 workers of a 2-core machine; the
#: quick preset's median step is 138-153 ms), scaled linearly with ``target_tets`` and, for the
#: floor robots, by :data:`~softsim.apps.experiment.robots.RELATIVE_STEP_TIME`; the analytic fake
#: robot costs its ``step_delay_s`` plus the collector's bookkeeping.
INCHWORM_STEP_S_PER_3000_TETS = 0.145
FAKE_STEP_OVERHEAD_S = 5e-5
#: Peak memory of a collection per gait step of the longest trajectory in a worker (bytes): the
#: input/state arrays (40 B) and the CSV text read back and compared at the end (~3 x 55 B).
MEMORY_BYTES_PER_STEP = 200
#: Bytes of one CSV row on disk.
DISK_BYTES_PER_STEP = 60
#: Above this estimated wall time (s) a collection is refused without ``--yes``.
HUGE_WALL_S = 12 * 3600.0
#: Above this estimated wall time (s) the estimate is printed before the work starts.
ANNOUNCE_WALL_S = 60.0


def step_time_s(robot: dict) -> float:
    """Estimated wall time (s) of one gait step of one worker for the ``[robot]`` settings."""
    if robot.get("factory") == "fake":
        return float(robot.get("params", {}).get("step_delay_s", 0.0)) + FAKE_STEP_OVERHEAD_S
    relative = RELATIVE_STEP_TIME.get(robot.get("factory", "inchworm"), 1.0)
    return relative * INCHWORM_STEP_S_PER_3000_TETS * max(1.0, float(robot.get("target_tets", 3000))) / 3000.0


def estimate_collection(specs, workers: int, step_s: float | None = None) -> dict:
    """Size and duration of collecting ``specs`` on ``workers`` parallel workers.

    Parameters
    ----------
    specs : list of TrajectorySpec
    workers : int
    step_s : float, optional
        Wall time of one gait step of one worker measured on this machine (s,
        :func:`softsim.apps.experiment.calibration.measured_step_time`); default
        :func:`step_time_s`, a reference figure.

    Returns
    -------
    dict
        ``steps`` (total gait steps), ``wall_s`` (estimated wall time, s: the larger of the longest
        trajectory and the total spread over the workers), ``memory_bytes`` (peak, all workers),
        ``disk_bytes`` (the CSV files), ``workers``, ``step_s`` (the step time of the first
        spec's robot it used) and ``step_source`` (``"measured"`` or ``"reference"``).
    """
    specs = list(specs)
    workers = max(1, min(int(workers), len(specs)))
    times = sorted((s.steps * (step_time_s(s.robot) if step_s is None else float(step_s)) for s in specs),
                   reverse=True)
    steps = sorted((s.steps for s in specs), reverse=True)
    factory = specs[0].robot.get("factory", "inchworm")
    memory = sum(steps[:workers]) * MEMORY_BYTES_PER_STEP + workers * WORKER_MEMORY_BYTES.get(factory, 400e6)
    return {"steps": sum(steps), "wall_s": max(times[0], sum(times) / workers), "memory_bytes": memory,
            "disk_bytes": sum(steps) * DISK_BYTES_PER_STEP, "workers": workers,
            "step_s": step_time_s(specs[0].robot) if step_s is None else float(step_s),
            "step_source": "reference" if step_s is None else "measured"}


def collection_estimate(specs, workers: int, yes: bool = False, measure=None) -> dict:
    """:func:`estimate_collection` with the step time measured on this machine where it matters.

    A collection of the FEM robot that the reference step time (:func:`step_time_s`) puts above
    :data:`ANNOUNCE_WALL_S` (so its estimate is printed) times a few steps of its robot first
    (``measure(spec, workers)``, default
    :func:`softsim.apps.experiment.calibration.measured_step_time`: about the start-up of one
    worker, ~10 s) and estimates from that. Shorter collections, the analytic fake robot (its
    step time is a setting) and collections the reference already finds huge (refused unless
    ``yes``) keep the reference figure.
    """
    specs = list(specs)
    estimate = estimate_collection(specs, workers)
    if not specs or specs[0].robot.get("factory") == "fake" or estimate["wall_s"] <= ANNOUNCE_WALL_S:
        return estimate
    if estimate["wall_s"] > HUGE_WALL_S and not yes:
        return estimate
    if measure is None:
        from .calibration import measured_step_time as measure
    return estimate_collection(specs, workers, step_s=measure(specs[0], estimate["workers"]))


def check_collection_size(estimate: dict, out_dir, yes: bool = False, log=None) -> None:
    """Refuse a collection that cannot fit, or that is huge unless ``yes``; announce a long one.

    Raises
    ------
    ConfigError
        The estimated memory exceeds this machine's, or the CSV files the free disk space of
        ``out_dir``; or, without ``yes``, the estimated wall time exceeds :data:`HUGE_WALL_S` or the
        memory half of this machine's.
    """
    import shutil
    import sys

    from ...errors import ConfigError

    step = estimate.get("step_s")
    basis = "" if step is None else (f" ({1e3 * step:.0f} ms a step, measured on this machine)"
                                     if estimate.get("step_source") == "measured" else
                                     f" ({1e3 * step:.0f} ms a step on a reference machine)")
    text = (f"{estimate['steps']:,} gait steps on {estimate['workers']} worker(s): about "
            f"{format_duration(estimate['wall_s'])}{basis}, {format_bytes(estimate['memory_bytes'])} of memory, "
            f"{format_bytes(estimate['disk_bytes'])} of files")
    try:
        ram = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        ram = None
    if ram and estimate["memory_bytes"] > ram:
        raise ConfigError(f"this collection needs more memory than the machine has ({format_bytes(ram)}): {text}")
    probe = Path(out_dir).absolute()
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    try:
        free = shutil.disk_usage(probe).free
    except OSError:
        free = None
    if free is not None and estimate["disk_bytes"] > free:
        raise ConfigError(f"this collection needs more disk space than {probe} has free ({format_bytes(free)}): {text}")
    huge = estimate["wall_s"] > HUGE_WALL_S or (ram and estimate["memory_bytes"] > 0.5 * ram)
    if huge and not yes:
        raise ConfigError(f"refusing a huge collection without --yes: {text}")
    if estimate["wall_s"] > ANNOUNCE_WALL_S:
        (log or (lambda line: print(line, file=sys.stderr, flush=True)))(f"collection: {text}")


def format_duration(seconds: float) -> str:
    """``95 s``, ``21 min``, ``3.4 h``, ``12 days``, ``3.1 years``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 2 * 3600:
        return f"{seconds / 60:.0f} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.1f} h"
    if seconds < 2 * 365 * 86400:
        return f"{seconds / 86400:.0f} days"
    return f"{seconds / (365 * 86400):.1f} years"


def format_bytes(n: float) -> str:
    """``512 B``, ``3.2 MB``, ``149 GB`` (powers of 1000)."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"
