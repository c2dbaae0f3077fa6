"""Parallel collection: a local process pool and a Dask LocalCluster give the serial result."""
import builtins
import os

import pytest

from softsim.errors import ConfigError
from softsim.apps.experiment.collect import collect_many
from softsim.apps.experiment.executors import LocalProcessExecutor, make_executor
from softsim.apps.experiment.threads import SINGLE_THREAD_ENV


def _specs(make_spec):
    return [make_spec(name=f"t{i}", policy=policy, steps=25, seed=i)
            for i, policy in enumerate(["random", "map-tracking", "random"])]


def _files(directory):
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def _worker_env():
    return {key: os.environ.get(key) for key in SINGLE_THREAD_ENV}


def test_process_pool_equals_serial_collection(tmp_path, make_spec):
    collect_many(_specs(make_spec), tmp_path / "serial", executor=None, progress=False)
    with make_executor(workers=2) as executor:
        results = collect_many(_specs(make_spec), tmp_path / "pool", executor, progress=False)
    assert [r.name for r in results] == ["t0", "t1", "t2"]
    assert _files(tmp_path / "pool") == _files(tmp_path / "serial")
    assert len(_files(tmp_path / "pool")) == 6


def test_dask_local_cluster_equals_process_pool(tmp_path, make_spec):
    pytest.importorskip("dask.distributed")
    with make_executor(workers=2) as executor:
        collect_many(_specs(make_spec), tmp_path / "pool", executor, progress=False)
    with make_executor(dask_local=2) as executor:
        collect_many(_specs(make_spec), tmp_path / "dask", executor, progress=False)
    assert _files(tmp_path / "dask") == _files(tmp_path / "pool")


def test_pool_workers_are_single_threaded_and_the_parent_env_is_restored(monkeypatch):
    for key in SINGLE_THREAD_ENV:
        monkeypatch.delenv(key, raising=False)
    with make_executor(workers=2) as executor:
        assert isinstance(executor, LocalProcessExecutor)
        env = executor.submit(_worker_env).result()
    assert env == SINGLE_THREAD_ENV
    assert all(key not in os.environ for key in SINGLE_THREAD_ENV)


def test_failures_in_workers_are_reported_together(tmp_path, make_spec):
    specs = [make_spec(name="ok", steps=10), make_spec(name="bad", steps=10, fail_at_step=4)]
    with make_executor(workers=2) as executor:
        with pytest.raises(Exception, match="1 of 2 trajectories failed: bad: .*failed at step 4"):
            collect_many(specs, tmp_path, executor, progress=False)
    assert (tmp_path / "ok.csv").exists() and (tmp_path / "bad.csv.part").exists()


def test_missing_dask_gives_an_install_hint(monkeypatch):
    real_import = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name.startswith(("dask", "distributed")):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    with pytest.raises(ConfigError, match=r"softsim\[cluster\]"):
        make_executor(dask_local=2)


@pytest.mark.parametrize("kwargs", [dict(scheduler="tcp://x:1", dask_local=2), dict(workers=0),
                                    dict(dask_local=-1)])
def test_invalid_executor_options_are_rejected(kwargs):
    with pytest.raises(ConfigError):
        make_executor(**kwargs).shutdown()


def test_duplicate_names_are_rejected(tmp_path, make_spec):
    with pytest.raises(ConfigError, match="unique"):
        collect_many([make_spec(name="a"), make_spec(name="a")], tmp_path, progress=False)


def test_a_running_dask_scheduler_is_used_by_address(tmp_path, make_spec):
    distributed = pytest.importorskip("dask.distributed")
    collect_many(_specs(make_spec)[:2], tmp_path / "serial", executor=None, progress=False)
    with distributed.LocalCluster(n_workers=1, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        with make_executor(scheduler=cluster.scheduler_address) as executor:
            assert executor.workers == 1
            collect_many(_specs(make_spec)[:2], tmp_path / "remote", executor, progress=False)
    assert _files(tmp_path / "remote") == _files(tmp_path / "serial")


def test_unreachable_scheduler_is_a_clear_error():
    pytest.importorskip("dask.distributed")
    with pytest.raises(ConfigError, match="cannot connect to the Dask scheduler"):
        make_executor(scheduler="tcp://127.0.0.1:9", connect_timeout_s=1.0)


def test_the_watchdog_kills_a_worker_when_the_watched_process_dies(tmp_path):
    """The Dask path: a worker watches the client's pid (not its parent) and dies with it."""
    import signal
    import subprocess
    import sys
    import time

    watched = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    code = ("import sys, time\n"
            "from softsim.apps.experiment.executors import die_with_parent\n"
            f"die_with_parent({watched.pid}, pdeathsig=False, poll_s=0.05)\n"
            "print('watching', flush=True)\n"
            "time.sleep(60)\n")
    worker = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE)
    try:
        while worker.stdout.readline().strip() != b"watching":  # (Taichi prints its banner first)
            assert worker.poll() is None
        assert worker.poll() is None
        watched.kill()
        watched.wait()
        worker.wait(timeout=5)
        assert worker.returncode == -signal.SIGKILL
    finally:
        for p in (watched, worker):
            if p.poll() is None:
                p.kill()
                p.wait()


def test_a_worker_whose_parent_is_already_gone_dies_at_once():
    import subprocess
    import sys

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    code = ("from softsim.apps.experiment.executors import die_with_parent\n"
            f"die_with_parent({dead.pid}, pdeathsig=False)\n"
            "print('survived')\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60)
    assert result.returncode == -9 and b"survived" not in result.stdout
