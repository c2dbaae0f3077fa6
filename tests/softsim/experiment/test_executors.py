"""Parallel collection: a local process pool and a Dask LocalCluster give the serial result."""
import builtins
import os

import pytest

from softsim.errors import ConfigError
from softsim.experiment.collect import collect_many
from softsim.experiment.executors import LocalProcessExecutor, make_executor
from softsim.experiment.threads import SINGLE_THREAD_ENV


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
