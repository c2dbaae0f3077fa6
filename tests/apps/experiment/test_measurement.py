"""The measurement model: noise statistics, backlash and lag, seeded reproducibility, and a
collection through it that keeps the truth, resumes byte-identically and leaves clean files alone."""
import json

import numpy as np
import pytest
from learning.data import TRUTH_COLUMNS, read_trajectory

from softsim.errors import ConfigError
from softsim.apps.experiment.collect import collect_trajectory
from softsim.apps.experiment.fake_robot import FakeInchworm
from softsim.apps.experiment.measurement import MeasurementModel

MOCAP = dict(sensor_position_mm=0.5, sensor_angle_deg=0.5)


def test_sensor_noise_has_zero_mean_and_the_configured_standard_deviation():
    model = MeasurementModel(sensor_position_mm=0.5, sensor_angle_deg=0.8, seed=3)
    true = np.tile([10.0, -4.0, 30.0], (20000, 1))
    noise = model.observe(true, trajectory_seed=11) - true
    # 20000 draws: the standard error of the mean is std / 141, of the std about std / 200
    np.testing.assert_allclose(noise.mean(axis=0), 0.0, atol=4 * 0.8 / 141)
    np.testing.assert_allclose(noise.std(axis=0), [0.5, 0.5, 0.8], rtol=0.03)
    assert abs(np.corrcoef(noise[:, 0], noise[:, 1])[0, 1]) < 0.03   # independent axes


def test_noise_is_a_pure_function_of_the_seeds_and_the_step():
    model = MeasurementModel(**MOCAP, actuation_mm=0.3, seed=1)
    x = np.array([1.0, 2.0, 179.9])
    assert np.array_equal(model.sense(x, 5, 7), model.sense(x, 5, 7))
    assert not np.array_equal(model.sense(x, 5, 7), model.sense(x, 6, 7))
    assert not np.array_equal(model.sense(x, 5, 7), model.sense(x, 5, 8))
    assert not np.array_equal(model.sense(x, 5, 7), MeasurementModel(**MOCAP, seed=2).sense(x, 5, 7))
    assert -180.0 < model.sense(x, 5, 7)[2] <= 180.0   # theta stays wrapped
    commands = np.random.default_rng(0).uniform(0, 30, (50, 2))
    np.testing.assert_array_equal(model.actuate(commands, 0, 30, 4), model.actuate(commands, 0, 30, 4))


def test_actuation_noise_statistics_and_clipping():
    model = MeasurementModel(actuation_mm=0.4)
    applied = model.actuate(np.full((20000, 2), 15.0), 0.0, 30.0, trajectory_seed=2)
    np.testing.assert_allclose((applied - 15.0).mean(axis=0), 0.0, atol=4 * 0.4 / 141)
    np.testing.assert_allclose((applied - 15.0).std(axis=0), 0.4, rtol=0.03)
    edge = model.actuate(np.zeros((500, 2)), 0.0, 30.0, trajectory_seed=2)
    assert edge.min() == 0.0 and (edge == 0.0).mean() > 0.4   # clipped to the cable range


def test_backlash_follows_only_beyond_half_the_play_and_the_lag_carries_the_previous_pull():
    play = MeasurementModel(backlash_mm=2.0)
    commands = np.array([[10.0, 10.0], [10.5, 9.5], [12.0, 8.0], [11.5, 8.5], [9.0, 11.0]])
    np.testing.assert_allclose(play.actuate(commands, 0, 30, 0)[:, 0], [10.0, 10.0, 11.0, 11.0, 10.0])
    np.testing.assert_allclose(play.actuate(commands, 0, 30, 0)[:, 1], [10.0, 10.0, 9.0, 9.0, 10.0])
    lag = MeasurementModel(history=0.25)
    steps = lag.actuate(np.array([[0.0, 0.0], [20.0, 20.0], [20.0, 20.0]]), 0, 30, 0)[:, 0]
    np.testing.assert_allclose(steps, [0.0, 15.0, 18.75])   # h[k] = 0.75 b[k] + 0.25 h[k-1]


def test_off_and_invalid_models():
    assert not MeasurementModel().enabled and MeasurementModel(history=0.1).enabled
    commands = np.random.default_rng(1).uniform(0, 30, (20, 2))
    np.testing.assert_array_equal(MeasurementModel().actuate(commands, 0, 30, 0), commands)
    with pytest.raises(ConfigError, match="history"):
        MeasurementModel(history=1.0)
    with pytest.raises(ConfigError, match="sensor_position_mm"):
        MeasurementModel(sensor_position_mm=-0.1)
    with pytest.raises(ConfigError, match="unknown measurement settings"):
        MeasurementModel.from_dict({"noise": 1.0})


REALISTIC = dict(**MOCAP, actuation_mm=0.2, backlash_mm=0.5, history=0.1, seed=4)


@pytest.mark.parametrize("policy", ["random", "map-tracking"])
def test_collection_records_the_measured_log_and_the_truth_that_replays_on_the_robot(tmp_path, policy, make_spec):
    from dataclasses import replace

    from softsim.units import m_to_mm, mm_to_m, rad_to_deg, wrap_degrees

    spec = replace(make_spec(policy=policy, steps=40), measurement=REALISTIC)
    path = collect_trajectory(spec, tmp_path, progress=False).csv_path
    assert path.read_text().splitlines()[0].endswith(",".join(TRUTH_COLUMNS))
    measured, truth = read_trajectory(path), read_trajectory(path, view="truth")
    assert measured.metadata["measurement"] == MeasurementModel(**REALISTIC).to_dict()
    model = MeasurementModel(**REALISTIC)
    np.testing.assert_array_equal(measured.states, model.observe(truth.states, spec.seed))
    np.testing.assert_array_equal(truth.inputs, model.actuate(measured.inputs, 0.0, 30.0, spec.seed))
    robot = FakeInchworm()
    robot.reset(mm_to_m(5.0), mm_to_m(-3.0), np.deg2rad(20.0))
    for k in range(truth.n_steps):   # the robot was stepped with the applied pulls
        s = robot.step(mm_to_m(truth.inputs[k, 0]), mm_to_m(truth.inputs[k, 1])).state
        np.testing.assert_array_equal(truth.states[k + 1], [m_to_mm(s[0]), m_to_mm(s[1]), wrap_degrees(rad_to_deg(s[2]))])


def test_a_measured_collection_resumes_byte_identically(tmp_path, monkeypatch, make_spec):
    from dataclasses import replace

    spec = replace(make_spec(policy="map-tracking", steps=45, chunk_steps=6), measurement=REALISTIC)
    whole = tmp_path / "whole"
    collect_trajectory(spec, whole, progress=False)
    original, calls = FakeInchworm.step, {"n": 0}

    class Killed(BaseException):
        pass

    def step(self, l1, l2):
        if calls["n"] == 27:
            raise Killed()
        calls["n"] += 1
        return original(self, l1, l2)

    monkeypatch.setattr(FakeInchworm, "step", step)
    with pytest.raises(Killed):
        collect_trajectory(spec, tmp_path / "resumed", progress=False)
    monkeypatch.setattr(FakeInchworm, "step", original)
    result = collect_trajectory(spec, tmp_path / "resumed", progress=False)
    assert result.resumed_from == 24
    for name in ("traj.csv", "traj.json"):
        assert (tmp_path / "resumed" / name).read_bytes() == (whole / name).read_bytes()


def test_a_model_with_zero_amplitudes_leaves_the_clean_files_unchanged(tmp_path, make_spec):
    from dataclasses import replace

    spec = make_spec(steps=20)
    off = replace(spec, measurement={"history": 0.0, "seed": 9})
    assert off.fingerprint() == spec.fingerprint()
    collect_trajectory(spec, tmp_path / "a", progress=False)
    collect_trajectory(off, tmp_path / "b", progress=False)
    for name in ("traj.csv", "traj.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert "measurement" not in json.loads((tmp_path / "a" / "traj.json").read_text())


def test_sensor_noise_is_white_so_the_measured_increments_carry_twice_its_variance():
    """What a learner sees: noise independent from step to step (lag-1 autocorrelation 0), so the
    noise of a measured increment x[k+1] - x[k] has variance 2 sigma^2 and lag-1 autocorrelation -1/2."""
    model = MeasurementModel(sensor_position_mm=0.5, sensor_angle_deg=0.8, seed=7)
    true = np.cumsum(np.full((5001, 3), [1.0, 0.5, 0.0]), axis=0)   # a straight walk
    noise = model.observe(true, trajectory_seed=3) - true
    def lag1(v):
        v = v - v.mean()
        return float(np.dot(v[1:], v[:-1]) / np.dot(v, v))
    for axis, sigma in enumerate([0.5, 0.5, 0.8]):   # standard errors: a correlation 1/71, a std 1 %
        assert abs(lag1(noise[:, axis])) < 0.06
        d = np.diff(noise[:, axis])
        np.testing.assert_allclose(d.std(), np.sqrt(2) * sigma, rtol=0.05)
        assert abs(lag1(d) + 0.5) < 0.06
