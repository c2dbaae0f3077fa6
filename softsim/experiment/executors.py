"""Where trajectories run: a ``concurrent.futures.Executor`` for local or cluster workers.

``make_executor()`` hides the choice behind the standard ``Executor`` interface (``submit``,
``map``, ``shutdown``, context manager):

* default: a local :class:`~concurrent.futures.ProcessPoolExecutor` (``spawn`` context) with
  ``workers`` processes;
* ``scheduler="tcp://host:port"``: the workers of a running Dask distributed cluster (the output
  folder must be on a file system the workers share);
* ``dask_local=N``: a :class:`dask.distributed.LocalCluster` of ``N`` single-threaded worker
  processes started (and stopped) for you.

Dask is an optional extra (``pip install softsim[cluster]``) and is imported only when asked for.
When more than one worker computes at once, the workers are made single-threaded (see
:mod:`softsim.experiment.threads`).
"""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import Executor, ProcessPoolExecutor

from ..errors import ConfigError
from .threads import SINGLE_THREAD_ENV, limit_threads


def make_executor(workers: int | None = None, scheduler: str | None = None,
                  dask_local: int | None = None, connect_timeout_s: float = 20.0) -> Executor:
    """An executor for trajectory collection.

    Parameters
    ----------
    workers : int, optional
        Local worker processes (default: the number of CPU cores). Ignored with Dask.
    scheduler : str, optional
        Address of a Dask scheduler, e.g. ``"tcp://10.0.0.5:8786"``.
    dask_local : int, optional
        Start a Dask ``LocalCluster`` with this many worker processes.
    connect_timeout_s : float
        How long to try to reach ``scheduler`` (s).

    Returns
    -------
    concurrent.futures.Executor
        Use it as a context manager; ``shutdown`` also stops a cluster it started.

    Raises
    ------
    ConfigError
        Both Dask options given, a non-positive count, or Dask is not installed.
    """
    if scheduler and dask_local:
        raise ConfigError("give either a Dask scheduler address or dask_local, not both")
    if scheduler or dask_local is not None:
        if dask_local is not None and dask_local < 1:
            raise ConfigError(f"dask_local must be >= 1, got {dask_local}")
        return DaskExecutor(scheduler=scheduler, n_workers=dask_local, timeout_s=connect_timeout_s)
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    return LocalProcessExecutor(workers)


class LocalProcessExecutor(ProcessPoolExecutor):
    """A ``spawn`` process pool whose workers are single-threaded when there are several.

    The thread-limiting environment variables are set in this process while the pool lives, so
    each worker process inherits them before it imports NumPy or Taichi; they are restored on
    :meth:`shutdown`.
    """

    def __init__(self, workers: int):
        self.workers = int(workers)
        self.single_threaded = self.workers > 1
        self._saved_env = {}
        if self.single_threaded:
            self._saved_env = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
            os.environ.update(SINGLE_THREAD_ENV)
        super().__init__(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                         initializer=limit_threads if self.single_threaded else None)

    def shutdown(self, wait=True, *, cancel_futures=False):
        super().shutdown(wait=wait, cancel_futures=cancel_futures)
        for key, value in self._saved_env.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        self._saved_env = {}


class DaskExecutor(Executor):
    """``Executor`` over a Dask distributed client (``Client.get_executor``, ``pure=False``).

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler.
    n_workers : int, optional
        Without ``scheduler``: start a ``LocalCluster(n_workers, processes=True,
        threads_per_worker=1)`` whose workers get the single-thread environment.
    timeout_s : float
        Connection timeout for ``scheduler`` (s).
    """

    def __init__(self, scheduler: str | None = None, n_workers: int | None = None, timeout_s: float = 20.0):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError("Dask is not installed; install the cluster extra: pip install 'softsim[cluster]'") from None
        self.cluster = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout=f"{float(timeout_s)}s")
            except (OSError, TimeoutError) as exc:
                raise ConfigError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
            self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))
        else:
            self.cluster = LocalCluster(n_workers=n_workers, processes=True, threads_per_worker=1,
                                        dashboard_address=None, env=dict(SINGLE_THREAD_ENV))
            self.client = Client(self.cluster)
            self.workers = n_workers
        self.single_threaded = True
        self._executor = self.client.get_executor(pure=False)

    def submit(self, fn, /, *args, **kwargs):
        return self._executor.submit(fn, *args, **kwargs)

    def map(self, fn, *iterables, timeout=None, chunksize=1):
        return self._executor.map(fn, *iterables, timeout=timeout)

    def shutdown(self, wait=True, *, cancel_futures=False):
        try:
            self._executor.shutdown(wait=wait)
        finally:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()
