"""The collection estimate rests on this machine's measured step time, not on a constant: a long
FEM collection times a few steps of its robot and extrapolates, and says the figure is measured."""
import dataclasses

import pytest

from softsim.apps.experiment import calibration, plan
from softsim.apps.experiment.calibration import measure_step_time, measured_step_time
from softsim.apps.experiment.plan import ANNOUNCE_WALL_S, check_collection_size, collection_estimate


def inchworm_specs(make_spec, steps, n=4):
    return [dataclasses.replace(make_spec(steps=steps, seed=i), robot={"factory": "inchworm", "target_tets": 3000})
            for i in range(n)]


class Clock:
    """A clock that advances by the given durations, one per call pair (tic, toc)."""

    def __init__(self, durations):
        self.durations, self.now, self.calls = list(durations), 0.0, 0

    def __call__(self):
        self.calls += 1
        if self.calls % 2 == 0:                    # the toc of a step
            self.now += self.durations.pop(0)
        return self.now


def test_the_measured_step_time_leaves_out_the_start_up_step_and_takes_the_median():
    clock = Clock([9.0, 0.30, 0.20, 0.25])        # the first step compiles; then 0.30, 0.20, 0.25 s
    step = measure_step_time({"factory": "fake", "params": {}}, 0.0, 30.0, steps=4, clock=clock)
    assert step == pytest.approx(0.25)


def test_a_measured_step_time_replaces_the_reference_in_the_estimate(make_spec):
    specs = inchworm_specs(make_spec, steps=1000)
    reference = plan.estimate_collection(specs, 2)
    assert reference["step_source"] == "reference"
    assert reference["step_s"] == pytest.approx(plan.INCHWORM_STEP_S_PER_3000_TETS)
    measured = plan.estimate_collection(specs, 2, step_s=0.5)
    assert measured["step_source"] == "measured" and measured["step_s"] == 0.5
    assert measured["wall_s"] == pytest.approx(4 * 1000 * 0.5 / 2)


def test_a_long_fem_collection_is_estimated_from_a_measured_step(tmp_path, make_spec):
    asked = []

    def measure(spec, workers):
        asked.append((spec.robot["factory"], workers))
        return 0.3                                   # this machine: twice as slow as the reference

    specs = inchworm_specs(make_spec, steps=800)
    estimate = collection_estimate(specs, workers=2, measure=measure)
    assert asked == [("inchworm", 2)]
    assert estimate["wall_s"] == pytest.approx(4 * 800 * 0.3 / 2)
    lines = []
    check_collection_size(estimate, tmp_path, log=lines.append)
    assert lines and "about 8 min (300 ms a step, measured on this machine)" in lines[0]


def test_short_fake_or_huge_collections_are_not_measured(make_spec):
    def measure(spec, workers):
        raise AssertionError("measured")

    short = inchworm_specs(make_spec, steps=int(ANNOUNCE_WALL_S / plan.INCHWORM_STEP_S_PER_3000_TETS / 8), n=2)
    assert collection_estimate(short, 2, measure=measure)["step_source"] == "reference"
    fake = [make_spec(steps=10 ** 7, step_delay_s=0.01)]
    assert collection_estimate(fake, 1, measure=measure)["step_source"] == "reference"
    huge = inchworm_specs(make_spec, steps=10 ** 6)
    assert collection_estimate(huge, 2, measure=measure)["step_source"] == "reference"   # refused unless --yes
    assert collection_estimate(huge, 2, yes=True, measure=lambda spec, workers: 0.1)["step_source"] == "measured"


def test_the_calibration_runs_in_a_spawned_worker_like_process(make_spec):
    """On the analytic fake robot with a step delay of 20 ms: the measured step is at least that."""
    spec = make_spec(steps=10, step_delay_s=0.02)
    step = measured_step_time(spec, workers=2, steps=3)
    assert 0.02 <= step < 1.0
    assert calibration.CALIBRATION_STEPS >= 2
