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
:mod:`softsim.apps.experiment.threads`).

Workers on this machine die with the process that started them (:func:`die_with_parent`): a
``kill -9`` of ``softsim experiment``/``collect`` must not leave orphans that go on writing the
trajectories a re-run resumes. Pool workers get ``PR_SET_PDEATHSIG = SIGKILL`` (Linux) and a
watchdog thread on the parent's pid; the workers of a Dask ``LocalCluster`` get the watchdog on
the client's pid with each task. (Workers of a remote Dask cluster are the cluster's business;
the per-trajectory lock of :mod:`softsim.apps.experiment.collect` keeps a second writer out.)
"""
from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
from concurrent.futures import Executor, ProcessPoolExecutor

from ...errors import ConfigError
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


_PR_SET_PDEATHSIG = 1
_watched = set()  # parent pids this process already watches


def die_with_parent(parent_pid: int, pdeathsig: bool = True, poll_s: float = 0.5) -> None:
    """Make this process kill itself (SIGKILL) as soon as the process ``parent_pid`` dies.

    Parameters
    ----------
    parent_pid : int
        The process to outlive by no more than ``poll_s`` (the pool's or client's pid).
    pdeathsig : bool
        Also ask Linux for ``PR_SET_PDEATHSIG = SIGKILL`` (immediate; only when ``parent_pid`` is
        this process's parent, and the signal comes when the *thread* that started this process
        ends, so use it only for workers started from the main thread).
    poll_s : float
        Watchdog polling interval (s).

    Idempotent per ``parent_pid``. If the parent is already gone, the process dies at once.
    """
    parent_pid = int(parent_pid)
    if parent_pid in _watched:
        return
    _watched.add(parent_pid)
    direct = os.getppid() == parent_pid
    if pdeathsig and direct and sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the watchdog remains
            pass
    start_time = _start_time(parent_pid)

    def alive() -> bool:
        if direct:
            return os.getppid() == parent_pid  # re-parented when the parent died
        return _process_alive(parent_pid, start_time)

    if not alive():
        _kill_self()
    thread = threading.Thread(target=_watchdog, args=(alive, float(poll_s)), daemon=True,
                              name=f"softsim-die-with-{parent_pid}")
    thread.start()


def _watchdog(alive, poll_s):
    import time
    while True:
        time.sleep(poll_s)
        if not alive():
            _kill_self()


def _kill_self():
    try:
        os.kill(os.getpid(), signal.SIGKILL)
    finally:  # pragma: no cover - not reached where SIGKILL exists
        os._exit(137)


def _start_time(pid):
    """Start time of ``pid`` in clock ticks (``/proc/PID/stat`` field 22), or None; guards against pid reuse."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return int(fh.read().rsplit(")", 1)[1].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _process_alive(pid, start_time=None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        if fields[0] in ("Z", "X"):  # a zombie has died; it only waits to be reaped
            return False
        if start_time is not None and int(fields[19]) != start_time:
            return False  # the pid was reused by another process
    except (OSError, ValueError, IndexError):
        pass
    return True


def _pool_worker_init(parent_pid, single_threaded):
    """Initializer of the pool's worker processes."""
    die_with_parent(parent_pid, pdeathsig=True)
    if single_threaded:
        limit_threads()


class LocalProcessExecutor(ProcessPoolExecutor):
    """A ``spawn`` process pool whose workers are single-threaded when there are several.

    The thread-limiting environment variables are set in this process while the pool lives, so
    each worker process inherits them before it imports NumPy or Taichi; they are restored on
    :meth:`shutdown`. Every worker dies with this process (:func:`die_with_parent`); submit from
    the thread that lives as long as the pool (the main thread).
    """

    def __init__(self, workers: int):
        self.workers = int(workers)
        self.single_threaded = self.workers > 1
        self.watch_pid = os.getpid()
        self._saved_env = {}
        if self.single_threaded:
            self._saved_env = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
            os.environ.update(SINGLE_THREAD_ENV)
        super().__init__(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                         initializer=_pool_worker_init, initargs=(os.getpid(), self.single_threaded))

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
        self.watch_pid = None  # workers of a remote cluster do not watch this process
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
            self.watch_pid = os.getpid()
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
