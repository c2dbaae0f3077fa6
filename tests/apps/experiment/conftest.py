"""Shared helpers of the experiment tests: specs on the analytic fake robot (fast)."""
import pytest

from softsim.apps.experiment.collect import TrajectorySpec


def fake_spec(name="traj", policy="random", steps=60, seed=3, chunk_steps=7, on_failure="error", **robot_params):
    options = {"lattice": {"low": -1.2, "high": 1.2, "spacing": 0.3}} if policy == "map-tracking" else {}
    return TrajectorySpec(name=name, policy=policy, steps=steps, seed=seed, start_pose=(5.0, -3.0, 20.0),
                          robot={"factory": "fake", "params": dict(robot_params)},
                          policy_options=options, chunk_steps=chunk_steps, on_failure=on_failure)


@pytest.fixture
def make_spec():
    return fake_spec
