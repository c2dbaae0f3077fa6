"""The floor robot's collection resumes exactly as the no-floor robot's does: an interrupted or
``kill -9``-ed collection of ``[robot] factory = "inchworm-floor"`` (the shipped 2,076-tet mesh,
``target_tets = 600``) reruns to files byte-identical to an uninterrupted run's.

The floor robot's next step starts from the body's displacements, so this holds only because its
checkpoint records them where they are not the positions minus the rest positions to the last bit
(``state__displacements``: a restore from the positions alone continued ~1e-13 mm off, and the
collector refuses a robot that does not restore bit for bit). With the fixed boxes a step now
ends on its release's guess, the settled body placed on the rear box, set as positions (the
release takes no Newton iteration), so there is nothing to record and the key is absent. The fast
test interrupts in-process (a subprocess, so that this process's Taichi state stays untouched);
the ``kill -9`` of a ``softsim collect`` run is in the slow selection.
"""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROBOT = {"factory": "inchworm-floor", "target_tets": 600, "mode": "quasi-static", "params": {}}

SCRIPT = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    import numpy as np
    from softsim.apps.experiment.threads import limit_threads
    limit_threads()
    from softsim.apps.inchworm.floor import FloorInchworm
    from softsim.apps.experiment.collect import TrajectorySpec, collect_trajectory, paths_for

    out = Path(sys.argv[1])
    spec = TrajectorySpec("floor", "random", steps=6, seed=3, chunk_steps=2, robot=json.loads(sys.argv[2]))
    collect_trajectory(spec, out / "straight", progress=False)

    class Interrupted(BaseException):
        pass

    original, calls = FloorInchworm.step, [0]
    def step(self, l1, l2, record=False):
        if calls[0] == 5:
            raise Interrupted()
        calls[0] += 1
        return original(self, l1, l2, record)
    FloorInchworm.step = step
    try:
        collect_trajectory(spec, out / "resumed", progress=False)
    except Interrupted:
        pass
    FloorInchworm.step = original
    with np.load(paths_for(spec, out / "resumed")["ckpt"], allow_pickle=False) as z:
        keys = sorted(z.files)
    result = collect_trajectory(spec, out / "resumed", progress=False)
    files = lambda d: {p.name: p.read_bytes() for p in sorted(d.iterdir())}
    print(json.dumps({"resumed_from": result.resumed_from, "checkpoint_keys": keys,
                      "identical": files(out / "straight") == files(out / "resumed"),
                      "names": sorted(files(out / "resumed"))}))
""")


def test_an_interrupted_floor_robot_collection_resumes_to_identical_files(tmp_path):
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path), json.dumps(ROBOT)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert "robot__state__positions" in result["checkpoint_keys"]
    assert result["resumed_from"] == 4          # the last checkpoint before the 6th step
    assert result["names"] == ["floor.csv", "floor.json"]
    assert result["identical"]
    sidecar = json.loads((tmp_path / "resumed" / "floor.json").read_text())
    assert sidecar["robot"]["factory"] == "inchworm-floor" and sidecar["mesh"]["n_tets"] == 2076


# ------------------------------------------------------------------ kill -9 (slow)
CONFIG = ("[experiment]\nbase = 'quick'\n[robot]\nfactory = 'inchworm-floor'\ntarget_tets = 600\n"
          "[collection]\nchunk_steps = 2\n")


def _cmd(out, config):
    return [sys.executable, "-m", "softsim.cli", "collect", "--policy", "random", "--steps", "10", "--seed", "4",
            "--trajectories", "1", "--workers", "1", "--config", str(config), "--no-progress", "--out", str(out)]


def _files(directory):
    return {p.name: p.read_bytes() for p in sorted(Path(directory).iterdir())}


def _rows(path):
    try:
        return path.read_bytes().count(b"\n") - 1
    except OSError:
        return -1


def _children(pid):
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[1]) == pid:
                        found.append(int(entry))
            except (OSError, ValueError, IndexError):
                pass
    return found


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


@pytest.mark.slow   # three collections of the floor robot in fresh processes: ~1.5 min on 2 cores
def test_kill_9_of_a_floor_robot_collection_reruns_to_an_uninterrupted_runs_files(tmp_path):
    if not Path("/proc/self/stat").exists():
        pytest.skip("needs /proc to find the worker process")
    config = tmp_path / "floor.toml"
    config.write_text(CONFIG)
    done = subprocess.run(_cmd(tmp_path / "straight", config), capture_output=True, timeout=600)
    assert done.returncode == 0, done.stderr.decode()[-2000:]
    expected = _files(tmp_path / "straight")
    out = tmp_path / "killed"
    proc = subprocess.Popen(_cmd(out, config), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    family = []
    try:
        part = out / "random-seed4.csv.part"
        deadline = time.monotonic() + 300
        while _rows(part) < 5 and time.monotonic() < deadline:   # past two checkpoints, mid-chunk
            time.sleep(0.05)
        assert _rows(part) >= 5, "the collection wrote no rows"
        family = [proc.pid] + _children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        deadline = time.monotonic() + 10
        while any(_alive(p) for p in family[1:]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(_alive(p) for p in family[1:]), "a worker outlived the killed run"
    finally:
        proc.kill()
        proc.wait()
        for pid in family[1:]:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
    assert (out / "random-seed4.csv.part").exists() and not (out / "random-seed4.csv").exists()
    rerun = subprocess.run(_cmd(out, config), capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    assert "afresh" not in rerun.stderr, rerun.stderr[-2000:]
    summary = json.loads([line for line in rerun.stdout.splitlines() if line.startswith("{")][-1])
    assert summary["resumed_from"] >= 4, summary        # it continued from a checkpoint
    assert _files(out) == expected
