"""Resumable incremental collection: content, byte-identical resume, failures kept, atomic finish."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from learning.data import read_trajectory

from softsim.errors import ConfigError
from softsim.apps.experiment.collect import CollectionError, collect_trajectory, paths_for
from softsim.apps.experiment.fake_robot import FakeInchworm, FakeInchwormParams
from softsim.units import m_to_mm, mm_to_m, rad_to_deg, wrap_degrees



class _Interrupted(BaseException):
    """Stands in for a kill: not an Exception, so nothing inside the collector catches it."""


def _interrupt_after(monkeypatch, n_steps):
    original, calls = FakeInchworm.step, {"n": 0}

    def step(self, l1, l2):
        if calls["n"] == n_steps:
            raise _Interrupted()
        calls["n"] += 1
        return original(self, l1, l2)

    monkeypatch.setattr(FakeInchworm, "step", step)


def _files(directory):
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


@pytest.mark.parametrize("policy", ["random", "map-tracking"])
def test_collected_file_replays_on_the_robot(tmp_path, policy, make_spec):
    spec = make_spec(policy=policy, steps=40)
    result = collect_trajectory(spec, tmp_path, progress=False)
    traj = read_trajectory(result.csv_path)
    assert traj.n_steps == 40 and not result.skipped
    assert np.all((traj.inputs >= 0) & (traj.inputs <= 30))
    assert traj.metadata["policy"] == policy and traj.metadata["seed"] == spec.seed
    robot = FakeInchworm(FakeInchwormParams())
    robot.reset(mm_to_m(5.0), mm_to_m(-3.0), np.deg2rad(20.0))
    assert np.allclose(traj.states[0], [5.0, -3.0, 20.0])
    for k in range(traj.n_steps):  # row k = state at the start of step k + the input applied in it
        s = robot.step(mm_to_m(traj.inputs[k, 0]), mm_to_m(traj.inputs[k, 1])).state
        expected = [m_to_mm(s[0]), m_to_mm(s[1]), wrap_degrees(rad_to_deg(s[2]))]
        np.testing.assert_array_equal(traj.states[k + 1], expected)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.csv", "traj.json"]


@pytest.mark.parametrize("policy, stop_after", [("random", 0), ("random", 23), ("random", 28),
                                                ("map-tracking", 31), ("random", 59)])
def test_interrupted_collection_resumes_to_identical_files(tmp_path, monkeypatch, policy, stop_after, make_spec):
    spec = make_spec(policy=policy, steps=60, chunk_steps=7)
    collect_trajectory(spec, tmp_path / "straight", progress=False)
    with monkeypatch.context() as m:
        _interrupt_after(m, stop_after)
        with pytest.raises(_Interrupted):
            collect_trajectory(spec, tmp_path / "resumed", progress=False)
    files = paths_for(spec, tmp_path / "resumed")
    assert files["part"].exists() and files["ckpt"].exists() and not files["csv"].exists()
    result = collect_trajectory(spec, tmp_path / "resumed", progress=False)
    assert result.resumed_from == (stop_after // 7) * 7
    assert _files(tmp_path / "resumed") == _files(tmp_path / "straight")


def test_rows_after_the_last_checkpoint_are_discarded_on_resume(tmp_path, monkeypatch, make_spec):
    spec = make_spec(steps=30, chunk_steps=10)
    collect_trajectory(spec, tmp_path / "a", progress=False)
    with monkeypatch.context() as m:
        _interrupt_after(m, 15)
        with pytest.raises(_Interrupted):
            collect_trajectory(spec, tmp_path / "b", progress=False)
    part = paths_for(spec, tmp_path / "b")["part"]
    with open(part, "ab") as fh:  # a crash in the middle of writing a chunk
        fh.write(b"10,1.0,2.0,3.0,4.")
    collect_trajectory(spec, tmp_path / "b", progress=False)
    assert _files(tmp_path / "b") == _files(tmp_path / "a")


def test_simulator_failure_raises_clearly_and_keeps_the_partial_data(tmp_path, make_spec):
    spec = make_spec(steps=30, chunk_steps=10, fail_at_step=17)
    with pytest.raises(CollectionError, match="failed at step 17") as err:
        collect_trajectory(spec, tmp_path, progress=False)
    part = paths_for(spec, tmp_path)["part"]
    assert str(part) in str(err.value)
    lines = part.read_text().splitlines()
    assert len(lines) == 1 + 18 and lines[-1].startswith("17,")  # header, steps 0..16, failing step 17
    assert not paths_for(spec, tmp_path)["csv"].exists()
    with pytest.raises(CollectionError, match="failed at step 17"):  # deterministic: fails again
        collect_trajectory(spec, tmp_path, progress=False)


def test_complete_trajectory_is_skipped_and_foreign_settings_are_refused(tmp_path, make_spec):
    spec = make_spec(steps=20)
    collect_trajectory(spec, tmp_path, progress=False)
    before = _files(tmp_path)
    again = collect_trajectory(spec, tmp_path, progress=False)
    assert again.skipped and _files(tmp_path) == before
    with pytest.raises(ConfigError, match="different settings"):
        collect_trajectory(make_spec(steps=20, seed=99), tmp_path, progress=False)


def test_partial_file_of_other_settings_is_refused(tmp_path, monkeypatch, make_spec):
    with monkeypatch.context() as m:
        _interrupt_after(m, 12)
        with pytest.raises(_Interrupted):
            collect_trajectory(make_spec(steps=20), tmp_path, progress=False)
    with pytest.raises(ConfigError, match="different settings"):
        collect_trajectory(make_spec(steps=25), tmp_path, progress=False)


def test_chunk_size_does_not_change_the_data(tmp_path, make_spec):
    collect_trajectory(make_spec(chunk_steps=1), tmp_path / "a", progress=False)
    collect_trajectory(make_spec(chunk_steps=1000), tmp_path / "b", progress=False)
    assert _files(tmp_path / "a") == _files(tmp_path / "b")


def test_sidecar_is_deterministic_json_with_units(tmp_path, make_spec):
    meta = json.loads(collect_trajectory(make_spec(), tmp_path, progress=False).csv_path.with_suffix(".json").read_text())
    assert meta["units"] == {"length": "mm", "angle": "deg"}
    assert meta["start_pose"] == {"y1_mm": 5.0, "y2_mm": -3.0, "theta_deg": 20.0}
    assert not any("time" in key for key in meta)


def _collect_cmd(out, config):
    return [sys.executable, "-m", "softsim.cli", "collect", "--policy", "map-tracking", "--steps", "150",
            "--seed", "4", "--config", str(config), "--chunk-steps", "10", "--no-progress", "--out", str(out)]


def test_kill_9_and_rerun_gives_the_same_file(tmp_path):
    config = tmp_path / "slow-fake.toml"
    config.write_text("[experiment]\nbase = 'quick'\n[robot]\nfactory = 'fake'\nparams = {step_delay_s = 0.01}\n")
    subprocess.run(_collect_cmd(tmp_path / "straight", config), check=True, capture_output=True, timeout=120)
    proc = subprocess.Popen(_collect_cmd(tmp_path / "killed", config), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    part = tmp_path / "killed" / "map-tracking-seed4.csv.part"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not part.exists() or part.read_text().count("\n") < 45):
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert part.exists() and not (tmp_path / "killed" / "map-tracking-seed4.csv").exists()
    subprocess.run(_collect_cmd(tmp_path / "killed", config), check=True, capture_output=True, timeout=120)
    assert _files(tmp_path / "killed") == _files(tmp_path / "straight")


def test_a_robot_that_does_not_restore_exactly_is_caught_on_resume(tmp_path, monkeypatch, make_spec):
    spec = make_spec(steps=30, chunk_steps=10)
    with monkeypatch.context() as m:
        _interrupt_after(m, 15)
        with pytest.raises(_Interrupted):
            collect_trajectory(spec, tmp_path, progress=False)
    original = FakeInchworm.set_checkpoint

    def sloppy(self, checkpoint):  # loses one bit of the state: resumed data would differ
        original(self, checkpoint)
        self._state = self._state + np.array([1e-15, 0.0, 0.0])

    monkeypatch.setattr(FakeInchworm, "set_checkpoint", sloppy)
    with pytest.raises(CollectionError, match="does not resume bit-exactly"):
        collect_trajectory(spec, tmp_path, progress=False)
    assert paths_for(spec, tmp_path)["part"].exists()  # nothing was thrown away


def test_resume_rests_on_equal_checkpoints_not_on_a_re_simulated_step(tmp_path, monkeypatch, make_spec):
    """A resume restores the checkpoint and compares the restored one with it (equality of
    values); it steps only the rows still missing (the collector once re-simulated the step
    before every checkpoint, and kept a second checkpoint for it)."""
    spec = make_spec(steps=30, chunk_steps=10)
    with monkeypatch.context() as m:
        _interrupt_after(m, 15)
        with pytest.raises(_Interrupted):
            collect_trajectory(spec, tmp_path / "a", progress=False)
    with np.load(paths_for(spec, tmp_path / "a")["ckpt"], allow_pickle=False) as z:
        assert int(z["meta__rows"]) == 10 and not [k for k in z.files if k.startswith("prev__")]
    steps = {"n": 0}
    original = FakeInchworm.step

    def counting(self, l1, l2):
        steps["n"] += 1
        return original(self, l1, l2)

    monkeypatch.setattr(FakeInchworm, "step", counting)
    collect_trajectory(spec, tmp_path / "a", progress=False)
    assert steps["n"] == 20                       # rows 10..29, nothing replayed
    collect_trajectory(spec, tmp_path / "b", progress=False)
    assert _files(tmp_path / "a") == _files(tmp_path / "b")


def _rewrite_checkpoint(spec, out, monkeypatch, edit):
    """Collect ``spec`` into ``out`` until an interruption after step 15, then rewrite its
    checkpoint's arrays with ``edit(arrays) -> arrays`` (another layout)."""
    with monkeypatch.context() as m:
        _interrupt_after(m, 15)
        with pytest.raises(_Interrupted):
            collect_trajectory(spec, out, progress=False)
    ckpt = paths_for(spec, out)["ckpt"]
    with np.load(ckpt, allow_pickle=False) as z:
        arrays = edit({k: z[k] for k in z.files})
    with open(ckpt, "wb") as fh:
        np.savez(fh, **arrays)


def test_a_checkpoint_the_robot_cannot_restore_starts_the_trajectory_afresh(tmp_path, monkeypatch, make_spec):
    """A checkpoint in another layout (e.g. written by an older softsim) is not guessed at: the
    trajectory is collected afresh, with a warning, and ends identical to an uninterrupted run."""
    spec = make_spec(steps=30, chunk_steps=10)
    _rewrite_checkpoint(spec, tmp_path / "a", monkeypatch,
                        lambda arrays: {k.replace("robot__state", "robot__pose"): v for k, v in arrays.items()})
    with pytest.warns(RuntimeWarning, match="the robot cannot restore this checkpoint .* afresh"):
        collect_trajectory(spec, tmp_path / "a", progress=False)
    collect_trajectory(spec, tmp_path / "b", progress=False)
    assert _files(tmp_path / "a") == _files(tmp_path / "b")


def test_a_checkpoint_with_other_entries_starts_the_trajectory_afresh(tmp_path, monkeypatch, make_spec):
    """A checkpoint the robot restores but whose entries differ from what the robot now records
    (e.g. component states keyed by position, as before the scene named its components) is another
    softsim's layout, not a failed bit-exact resume: the trajectory is collected afresh, with a
    warning, and ends identical to an uninterrupted run."""
    spec = make_spec(steps=30, chunk_steps=10)
    # an entry today's robot does not record
    _rewrite_checkpoint(spec, tmp_path / "a", monkeypatch,
                        lambda arrays: {**arrays, "robot__multiplier__3-left_cable": np.float64(0.0)})
    with pytest.warns(RuntimeWarning, match="written by another softsim version .* afresh"):
        collect_trajectory(spec, tmp_path / "a", progress=False)
    collect_trajectory(spec, tmp_path / "b", progress=False)
    assert _files(tmp_path / "a") == _files(tmp_path / "b")


def test_truncate_on_failure_ends_the_trajectory_deterministically(tmp_path, make_spec):
    spec = make_spec(steps=30, chunk_steps=10, on_failure="truncate", fail_at_step=17)
    with pytest.warns(RuntimeWarning, match="stopped early at step 17"):
        result = collect_trajectory(spec, tmp_path / "a", progress=False)
    traj = read_trajectory(result.csv_path)
    assert result.steps == traj.n_steps == 17
    assert traj.metadata["stopped_early"]["at_step"] == 17 and "SolverDivergedError" in traj.metadata["stopped_early"]["error"]
    again = collect_trajectory(spec, tmp_path / "a", progress=False)
    assert again.skipped and again.steps == 17 and again.stopped_early["at_step"] == 17
    with pytest.warns(RuntimeWarning):
        collect_trajectory(spec, tmp_path / "b", progress=False)
    assert _files(tmp_path / "a") == _files(tmp_path / "b")


def test_a_robot_that_returns_an_invalid_state_stops_the_collection_by_name(tmp_path, monkeypatch, make_spec):
    original = FakeInchworm.step

    def nan_step(self, l1, l2):
        result = original(self, l1, l2)
        result.state[0] = np.nan
        return result

    monkeypatch.setattr(FakeInchworm, "step", nan_step)
    with pytest.raises(CollectionError, match=r"trajectory 'traj', step 0: the robot returned an invalid state"):
        collect_trajectory(make_spec(steps=5), tmp_path, progress=False)
