"""Thread limits for worker processes: one worker, one core.

When several trajectories run in parallel, every worker must compute single-threaded, or the
BLAS/MKL/OpenMP pools and Taichi's CPU threads of all workers fight over the same cores (and a
single-threaded PARDISO is bit-deterministic). :data:`SINGLE_THREAD_ENV` is set in the
environment *before* a worker process starts (so libraries read it when they load);
:func:`limit_threads` applies the same limit inside a running process (threadpoolctl for
libraries already loaded) and marks Taichi to be initialised with one CPU thread.
"""
from __future__ import annotations

import os

SINGLE_THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
    "VECLIB_MAXIMUM_THREADS": "1",
    "SOFTSIM_NUM_THREADS": "1",
}

_limits = []  # keeps threadpoolctl's limiter alive in this process


def limit_threads() -> None:
    """Make this process compute single-threaded (idempotent)."""
    os.environ.update(SINGLE_THREAD_ENV)
    if not _limits:
        try:
            from threadpoolctl import threadpool_limits
            _limits.append(threadpool_limits(limits=1))
        except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn
            _limits.append(None)


def apply_taichi_thread_limit() -> None:
    """Initialise Taichi with one CPU thread if this process was limited and Taichi is not yet up."""
    if os.environ.get("SOFTSIM_NUM_THREADS") != "1":
        return
    from ... import backend

    if not backend.settings()["initialized"]:
        backend.init(num_threads=1)
