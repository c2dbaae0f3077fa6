"""This machine's gait-step time, measured: what the estimate of a long collection rests on.

The estimate :func:`softsim.apps.experiment.plan.collection_estimate` prints before a long
collection used to scale a constant measured elsewhere (145 ms a step); on a loaded 2-core
machine the quick preset then took twice the time it announced. Now it times a few gait steps
of the collection's own robot, built as a worker builds it, in a worker-like process (spawned,
single-threaded when several workers run at once, as :mod:`softsim.apps.experiment.executors`
makes them), so the figure includes this machine's speed and its present load.

The first step is left out (it includes the robot's start-up: kernel compilation, the warm-start
library); the estimate uses the median of the others.
"""
from __future__ import annotations

import multiprocessing
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ...units import mm_to_m
from .robots import make_robot

#: Gait steps timed by a calibration (the first is start-up, the median of the others counts).
CALIBRATION_STEPS = 6


def measure_step_time(robot: dict, input_low_mm: float, input_high_mm: float, steps: int = CALIBRATION_STEPS,
                      clock=time.perf_counter) -> float:
    """Median wall time (s) of gait steps 2 .. ``steps`` of a fresh robot, in this process.

    Parameters
    ----------
    robot : dict
        The ``[robot]`` settings (:func:`softsim.apps.experiment.plan.robot_settings`).
    input_low_mm, input_high_mm : float
        The input range of the collection (mm): the timed steps pull uniformly at random in it
        (seeded), as the random policy does.
    steps : int
        Steps to time, at least 2 (the first is left out).
    clock : callable
        Seconds (default ``time.perf_counter``).
    """
    steps = max(2, int(steps))
    machine = make_robot(robot)
    pulls = np.random.default_rng(0).uniform(input_low_mm, input_high_mm, (steps, 2))   # as the random policy
    times = []
    for l1, l2 in pulls:
        tic = clock()
        machine.step(mm_to_m(l1), mm_to_m(l2))
        times.append(clock() - tic)
    return float(statistics.median(times[1:]))


def measured_step_time(spec, workers: int, steps: int = CALIBRATION_STEPS) -> float:
    """:func:`measure_step_time` for the robot and inputs of ``spec`` (a
    :class:`~softsim.apps.experiment.collect.TrajectorySpec`) in a spawned worker process,
    single-threaded when ``workers`` > 1 (as the collection's workers are)."""
    from .executors import _pool_worker_init
    from .threads import SINGLE_THREAD_ENV

    single = int(workers) > 1
    saved = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV} if single else {}
    if single:
        os.environ.update(SINGLE_THREAD_ENV)   # inherited by the spawned process before it imports NumPy
    try:
        with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"), initializer=_pool_worker_init,
                                 initargs=(os.getpid(), single)) as pool:
            return pool.submit(measure_step_time, spec.robot, spec.input_low_mm, spec.input_high_mm, steps).result()
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
