"""Input policies: pure functions of (settings, state, history); map tracking covers more."""
import numpy as np
import pytest

from learning.data import Trajectory
from learning.excitation import coverage, max_activation
from learning.normalization import paper_input_normalizer
from learning.policy import MapTrackingPolicy, RandomPolicy, make_policy
from learning.rbf import RBFLattice

from toy_robot import run_policy


def test_random_policy_is_uniform_in_bounds_and_reproducible():
    pol = RandomPolicy(low_mm=2.0, high_mm=12.0, seed=3)
    traj = run_policy(pol, 400)
    assert traj.inputs.min() >= 2.0 and traj.inputs.max() <= 12.0
    assert abs(traj.inputs.mean() - 7.0) < 0.5
    again = run_policy(RandomPolicy(low_mm=2.0, high_mm=12.0, seed=3), 400)
    assert np.array_equal(again.inputs, traj.inputs)
    assert not np.array_equal(run_policy(RandomPolicy(2.0, 12.0, seed=4), 400).inputs, traj.inputs)


def test_random_policy_depends_only_on_the_step_count():
    pol = RandomPolicy(seed=7)
    history = Trajectory(np.ones((5, 2)), np.zeros((6, 3)))
    other = Trajectory(np.zeros((5, 2)), np.ones((6, 3)))
    assert pol([0, 0, 0], history) == RandomPolicy(seed=7)([9, 9, 9], other)
    assert pol([0, 0, 0], None) != pol([0, 0, 0], history)


def test_map_tracking_cached_answers_equal_a_fresh_instance():
    traj = run_policy(MapTrackingPolicy(seed=1), 120)
    cached = MapTrackingPolicy(seed=1)
    for k in range(0, 121, 7):                                # forward, as a collector does
        h = traj.head(k)
        assert cached(h.states[-1], h) == MapTrackingPolicy(seed=1)(h.states[-1], h)
    h = traj.head(40)                                          # a restart from a shorter history
    assert cached(h.states[-1], h) == MapTrackingPolicy(seed=1)(h.states[-1], h)
    altered = Trajectory(h.inputs[::-1].copy(), h.states)     # a different history of equal length
    assert cached(h.states[-1], altered) == MapTrackingPolicy(seed=1)(h.states[-1], altered)


def test_map_tracking_stays_in_bounds_and_replays_exactly():
    a = run_policy(MapTrackingPolicy(low_mm=5.0, high_mm=25.0, seed=2), 150)
    b = run_policy(MapTrackingPolicy(low_mm=5.0, high_mm=25.0, seed=2), 150)
    assert np.array_equal(a.inputs, b.inputs)
    assert a.inputs.min() >= 5.0 and a.inputs.max() <= 25.0


def test_map_tracking_covers_more_of_the_map_than_random_at_equal_length():
    lat, norm = RBFLattice(), paper_input_normalizer()
    steps = 1500
    cov = {}
    for name, pol in (("random", RandomPolicy(seed=5)), ("map", MapTrackingPolicy(seed=5))):
        Z, _ = run_policy(pol, steps).pairs()
        cov[name] = coverage(max_activation(lat, norm.transform(Z)), 0.5, lat)
    assert cov["map"]["whole"] > cov["random"]["whole"] + 0.05
    assert cov["map"]["slice"] > cov["random"]["slice"]


def test_make_policy_by_name():
    assert isinstance(make_policy("map-tracking", seed=1), MapTrackingPolicy)
    assert make_policy("random", seed=2).to_dict()["seed"] == 2
    with pytest.raises(ValueError, match="unknown policy"):
        make_policy("brownian")
    with pytest.raises(ValueError):
        RandomPolicy(low_mm=5, high_mm=5)


def test_planning_policy_fits_the_known_turn_model_and_replays_exactly():
    from toy_robot import toy_increment

    policy = MapTrackingPolicy(seed=4, lookahead=1.0, model_warmup=10)
    traj = run_policy(policy, 40)
    coef = policy.turn_model(traj)
    grid = np.random.default_rng(0).uniform(0, 30, (50, 2))
    truth = toy_increment(grid[:, 0], grid[:, 1], 0.0)[:, 2]   # quadratic in (l1, l2): exactly representable
    np.testing.assert_allclose(policy._features(grid[:, 0], grid[:, 1]) @ coef, truth, atol=1e-6)
    again = run_policy(MapTrackingPolicy(seed=4, lookahead=1.0, model_warmup=10), 40)
    np.testing.assert_array_equal(traj.inputs, again.inputs)
    greedy = run_policy(MapTrackingPolicy(seed=4), 40)
    assert not np.array_equal(traj.inputs[10:], greedy.inputs[10:])   # the plan changes the inputs
    np.testing.assert_array_equal(traj.inputs[:10], greedy.inputs[:10])  # ... only after the warm-up
    assert policy.to_dict()["lookahead"] == 1.0 and "lookahead" not in MapTrackingPolicy().to_dict()
