"""``kill -9`` during a parallel collection: no orphan survives, no second writer, exact resume.

Each test runs ``softsim collect`` (two trajectories of the fake robot in parallel) in a
subprocess, kills it with SIGKILL once rows are on disk -- the main process alone, one worker
alone, or both -- checks that no process of the killed run is left, re-runs the command and
compares every file with an uninterrupted run, byte for byte. Both executors: the local process
pool and a Dask LocalCluster.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

CONFIG = "[experiment]\nbase = 'quick'\n[robot]\nfactory = 'fake'\nparams = {step_delay_s = 0.05}\n"
NAMES = ("random-seed1", "random-seed2")
EXECUTORS = {"pool": ("--workers", "2"), "dask": ("--dask-local", "2")}


def _cmd(out, config, *extra):
    return [sys.executable, "-m", "softsim.cli", "collect", "--policy", "random", "--steps", "100", "--seed", "1",
            "--trajectories", "2", "--config", str(config), "--chunk-steps", "10", "--no-progress",
            "--out", str(out), *extra]


def _files(directory):
    return {p.name: p.read_bytes() for p in sorted(Path(directory).iterdir())}


def _stat_fields(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()
    except OSError:
        return None


def _alive(pid):
    """Running (not gone, not a zombie waiting to be reaped)."""
    fields = _stat_fields(pid)
    return fields is not None and fields[0] not in ("Z", "X")


def _ours(pid, marker):
    """``pid`` is still a process started by this test (its environment carries ``marker``)."""
    try:
        with open(f"/proc/{pid}/environ", "rb") as fh:
            return f"SOFTSIM_KILL_TEST={marker}".encode() in fh.read().split(b"\0")
    except OSError:
        return False


def _descendants(pid):
    children = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            fields = _stat_fields(entry)
            if fields is not None:
                children.setdefault(int(fields[1]), []).append(int(entry))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def _wait_for(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _rows(path):
    try:
        return path.read_bytes().count(b"\n") - 1
    except OSError:
        return -1


def _writer_pid(lock):
    try:
        text = lock.read_text().split()
    except OSError:
        return None
    return int(text[0]) if text else None


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    if not Path("/proc/self/stat").exists():
        pytest.skip("needs /proc to find the worker processes")
    root = tmp_path_factory.mktemp("kill")
    config = root / "slow-fake.toml"
    config.write_text(CONFIG)
    subprocess.run(_cmd(root / "straight", config, "--workers", "1"), check=True, capture_output=True, timeout=120)
    return root, config, _files(root / "straight")


# The process pool in the default run; the Dask variants (about 85 s on 2 cores) in the slow
# selection -- test_executors.py checks in the default run that Dask collects the same files.
# Killing both processes at once (16 s) is slow too: the main and worker cases cover each side.
@pytest.mark.parametrize("executor", [pytest.param(name, marks=pytest.mark.slow) if name == "dask" else name
                                      for name in EXECUTORS])
@pytest.mark.parametrize("victim", ["main", "worker", pytest.param("both", marks=pytest.mark.slow)])
def test_kill_9_leaves_no_orphan_and_the_rerun_equals_an_uninterrupted_run(setup, executor, victim):
    root, config, expected = setup
    out = root / f"{executor}-{victim}"
    if executor == "dask":
        pytest.importorskip("dask.distributed")
    marker = f"{os.getpid()}-{executor}-{victim}-{time.monotonic_ns()}"
    proc = subprocess.Popen(_cmd(out, config, *EXECUTORS[executor]), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, env={**os.environ, "SOFTSIM_KILL_TEST": marker})
    family = []
    try:
        parts = [out / f"{n}.csv.part" for n in NAMES]
        locks = [out / f"{n}.lock" for n in NAMES]
        _wait_for(lambda: all(_rows(p) >= 20 for p in parts) and all(_writer_pid(lk) for lk in locks), 60,
                  "both trajectories to have rows on disk")
        family = _descendants(proc.pid)
        writers = [_writer_pid(lk) for lk in locks]
        assert set(writers) <= set(family), "the trajectories must be written by worker processes"
        assert len(set(writers)) == 2, "two trajectories, two writers"
        if victim in ("main", "both"):
            os.kill(proc.pid, signal.SIGKILL)
        if victim in ("worker", "both"):
            os.kill(writers[0], signal.SIGKILL)
        if victim == "both":
            for pid in family:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        proc.wait(timeout=60)
        if victim == "worker":  # the main process reports the dead worker, or Dask retries the task
            stderr = proc.stderr.read().decode()
            assert proc.returncode in (0, 2), stderr
            assert proc.returncode == 0 or "a worker process died" in stderr, stderr
        # at 50 ms a step, a worker that outlived its parent would still be writing for seconds
        _wait_for(lambda: not any(_alive(pid) for pid in family), 2.0, "the killed run's processes to exit")
    finally:  # never leave a process behind, even when the test fails
        proc.kill()
        proc.wait()
        for pid in family:
            if _ours(pid, marker):
                os.kill(pid, signal.SIGKILL)
    rerun = subprocess.run(_cmd(out, config, *EXECUTORS[executor]), capture_output=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr.decode()[-2000:]
    assert _files(out) == expected


def test_a_second_run_refuses_while_the_first_is_writing(tmp_path):
    config = tmp_path / "slow-fake.toml"
    config.write_text(CONFIG)
    cmd = [sys.executable, "-m", "softsim.cli", "collect", "--policy", "random", "--steps", "400", "--seed", "1",
           "--config", str(config), "--chunk-steps", "10", "--no-progress", "--out", str(tmp_path / "out")]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        part, lock = tmp_path / "out" / "random-seed1.csv.part", tmp_path / "out" / "random-seed1.lock"
        _wait_for(lambda: _rows(part) >= 5 and _writer_pid(lock), 60, "the first run to write")
        before = part.read_bytes()
        second = subprocess.run(cmd, capture_output=True, timeout=60)
        assert second.returncode == 2
        lines = [line for line in second.stderr.decode().splitlines() if line.strip()]
        assert lines == [f"softsim collect: error: another softsim process (pid {first.pid}) is writing "
                         "random-seed1; wait for it or kill it"]
        assert part.read_bytes().startswith(before)  # the second run did not touch the part file
    finally:
        first.kill()
        first.wait()
