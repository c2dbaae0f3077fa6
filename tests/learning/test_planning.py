"""learning.planning: reference paths, step models, the sampling MPC planner and the closed loop,
on the toy robot whose dynamics are known exactly (tests/learning/toy_robot.py)."""
import math

import numpy as np
import pytest
from learning.data import wrap_degrees
from learning.errors import DataError
from learning.model import DynamicsModel
from learning.normalization import Normalizer
from learning.planning import (RigidStepTable, SamplingPlanner, body_increments, candidate_inputs, circle_path,
                               compose, distance_to_curve, increment_step_model, lattice_increment_model,
                               line_path, polyline_path, read_points_csv, run_closed_loop, tracking_errors)
from learning.rbf import RBFLattice

from toy_robot import toy_increment


def toy_plant(start):
    """The toy robot as a plant: ``step(u) -> measured state``."""
    state = np.asarray(start, dtype=float).copy()

    def step(u):
        state[:] = state + toy_increment(u[0], u[1], state[2])
        state[2] = wrap_degrees(state[2])
        return state.copy()
    return step


EXACT = increment_step_model(lambda Z: toy_increment(Z[:, 0], Z[:, 1], Z[:, 2]))


def wrong_model(forward=0.7, turn=1.4):
    """The toy's dynamics with the stride and the turn misjudged."""
    def predict(Z):
        d = toy_increment(Z[:, 0], Z[:, 1], Z[:, 2])
        return np.column_stack([forward * d[:, 0], forward * d[:, 1], turn * d[:, 2]])
    return increment_step_model(predict)


def track(model, reference, candidates, horizon=1, heading_weight_mm=10.0):
    planner = SamplingPlanner(model, candidates, horizon=horizon, heading_weight_mm=heading_weight_mm)
    result = run_closed_loop(planner, toy_plant(reference.start_state), reference.start_state, reference)
    return result, tracking_errors(result.states, reference)


# ----------------------------------------------------------------------------------------------
# the planner in closed loop

def test_an_exact_model_tracks_a_feasible_line_exactly():
    # the toy steps 0.8 l + 0.01 l^2 = 9 mm straight ahead for l1 = l2 = 10 mm, a grid candidate
    reference = line_path(90.0, direction_deg=30.0, spacing_mm=9.0)
    result, errors = track(EXACT, reference, candidate_inputs(0.0, 30.0, grid=7, samples=20))
    assert errors["steps"] == 10
    assert errors["position_max_mm"] < 1e-9 and errors["heading_max_deg"] < 1e-9
    np.testing.assert_array_equal(result.inputs, np.full((10, 2), 10.0))
    np.testing.assert_allclose(result.predicted, result.states[1:], atol=1e-12)  # the model is the plant


def test_on_a_circle_an_exact_model_is_near_zero_and_a_wrong_model_is_worse():
    reference = circle_path(60.0, spacing_mm=6.0)
    candidates = candidate_inputs(0.0, 30.0, grid=16, samples=100, seed=1)
    _, exact = track(EXACT, reference, candidates, horizon=2)
    _, wrong = track(wrong_model(), reference, candidates, horizon=2)
    # two inputs cannot set the three body-frame components of a circle's chord step exactly:
    # the floor is set by the toy's physics and the candidate spacing (a tenth of a 6 mm step)
    assert exact["position_rms_mm"] < 0.6 and exact["heading_rms_deg"] < 3.0
    assert exact["cross_track_max_mm"] < 1.0
    assert wrong["position_rms_mm"] > 3 * exact["position_rms_mm"]
    # closed loop corrects the wrong model: it still follows the circle (a few mm, not drifting off)
    assert wrong["position_max_mm"] < 10.0


def test_the_closed_loop_measures_after_every_step_and_reports_each_step():
    reference = line_path(30.0, spacing_mm=6.0)
    seen = []
    planner = SamplingPlanner(wrong_model(), candidate_inputs(0, 30, grid=5))
    result = run_closed_loop(planner, toy_plant(reference.start_state), reference.start_state, reference,
                             n_steps=7, on_step=lambda k, x, u, x_new: seen.append((k, x.copy(), u.copy(), x_new.copy())))
    assert [s[0] for s in seen] == list(range(7)) and result.states.shape == (8, 3)
    for k, x, u, x_new in seen:   # each plan starts from the measured state, not the predicted one
        np.testing.assert_array_equal(x, result.states[k])
        np.testing.assert_array_equal(x_new, result.states[k + 1])
        np.testing.assert_array_equal(u, result.inputs[k])
    # after the end of the path the target stays at its last waypoint
    assert tracking_errors(result.states, reference)["steps"] == 7


def test_a_wider_beam_never_plans_worse_by_its_own_cost_and_beam_zero_is_all():
    reference = circle_path(40.0, spacing_mm=8.0)
    candidates = candidate_inputs(0, 30, grid=6, samples=10)
    x = reference.start_state + [1.0, -2.0, 5.0]
    full = SamplingPlanner(EXACT, candidates, horizon=3, beam=0).plan(x, reference, 2)
    same = SamplingPlanner(EXACT, candidates, horizon=3, beam=len(candidates)).plan(x, reference, 2)
    narrow = SamplingPlanner(EXACT, candidates, horizon=3, beam=2).plan(x, reference, 2)
    np.testing.assert_array_equal(full.input, same.input)
    assert full.cost <= narrow.cost


@pytest.mark.parametrize("kwargs, message", [({"horizon": 0}, "horizon must be >= 1"),
                                             ({"heading_weight_mm": -1.0}, "heading_weight_mm"),
                                             ({"beam": -1}, "beam must be >= 0")])
def test_the_planner_refuses_bad_settings(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SamplingPlanner(EXACT, candidate_inputs(0, 30, grid=3), **kwargs)


def test_a_model_that_predicts_nan_is_an_error_not_a_silent_choice():
    planner = SamplingPlanner(increment_step_model(lambda Z: np.full((len(Z), 3), np.nan)), candidate_inputs(0, 30, 3))
    with pytest.raises(ValueError, match="non-finite"):
        planner.plan(np.zeros(3), line_path(10.0), 0)


# ----------------------------------------------------------------------------------------------
# step models

def test_a_table_of_steps_measured_from_one_pose_predicts_them_exactly_from_any_pose():
    candidates = candidate_inputs(0.0, 30.0, grid=4, samples=5)
    origin = np.zeros((len(candidates), 3))
    ends = EXACT(origin, candidates)
    table = RigidStepTable.from_steps(candidates, origin, ends)
    rng = np.random.default_rng(3)
    poses = np.column_stack([rng.uniform(-50, 50, (len(candidates), 2)), rng.uniform(-180, 180, len(candidates))])
    np.testing.assert_allclose(table(poses, candidates), EXACT(poses, candidates), atol=1e-10)
    shuffled = candidates[::-1]
    np.testing.assert_allclose(table(poses, shuffled), EXACT(poses, shuffled), atol=1e-10)
    with pytest.raises(ValueError, match="not in the table"):
        table(poses[:1], [[1.234, 5.0]])
    with pytest.raises(ValueError, match="distinct"):
        RigidStepTable([[1.0, 2.0], [1.0, 2.0]], np.zeros((2, 3)))


def test_body_increments_and_compose_are_inverse():
    rng = np.random.default_rng(0)
    a = np.column_stack([rng.normal(0, 20, (50, 2)), rng.uniform(-180, 180, 50)])
    b = np.column_stack([rng.normal(0, 20, (50, 2)), rng.uniform(-180, 180, 50)])
    np.testing.assert_allclose(compose(a, body_increments(a, b)), b, atol=1e-10)
    # heading 90 deg: a step along +y1 in the world is a step to the right in the body frame
    np.testing.assert_allclose(body_increments([[0, 0, 90.0]], [[3.0, 0, 90.0]]), [[0.0, -3.0, 0.0]], atol=1e-12)


def test_the_separable_lattice_evaluation_is_the_dense_reference():
    lattice = RBFLattice(-1.2, 1.2, 0.3, width=0.45)
    rng = np.random.default_rng(2)
    weights = rng.normal(size=(lattice.n_nodes, 3))
    model = DynamicsModel(lattice, weights, Normalizer.from_bounds([0, 0, -180], [30, 30, 180]),
                          Normalizer.from_bounds([-100, -50, -180], [100, 50, 180]), ts=1.0, cutoff=4.0)
    Z = np.column_stack([rng.uniform(0, 30, (200, 2)), rng.uniform(-180, 180, 200)])
    fast = lattice_increment_model(model)(Z)
    dense = model.state_normalizer.inverse_transform_increment(
        model.ts * lattice.activations(model.normalise_inputs(Z)) @ weights)
    np.testing.assert_allclose(fast, dense, rtol=1e-12, atol=1e-10)
    # the model's own sparse evaluation drops units beyond 4 widths: exp(-16) ~ 1e-7 of a weight
    np.testing.assert_allclose(fast, model.predict_increment(Z), atol=1e-5 * np.abs(dense).max())


# ----------------------------------------------------------------------------------------------
# reference paths

def test_circle_waypoints_lie_on_the_circle_at_equal_arc_steps_with_tangent_headings():
    ref = circle_path(50.0, centre_mm=(10.0, 70.0), spacing_mm=7.0, turns=1.0)
    r = np.linalg.norm(ref.waypoints - [10.0, 70.0], axis=1)
    np.testing.assert_allclose(r, 50.0)
    steps = np.linalg.norm(np.diff(ref.waypoints, axis=0), axis=1)
    assert steps.max() - steps.min() < 1e-9 and steps.max() <= 7.0
    assert ref.n_steps == math.ceil(2 * math.pi * 50 / 7.0)
    np.testing.assert_allclose(ref.waypoints[0], [10.0, 20.0])          # below the centre
    np.testing.assert_allclose(ref.waypoints[-1], ref.waypoints[0], atol=1e-9)
    radial = (ref.waypoints - [10.0, 70.0]) / 50.0
    tangent = np.column_stack([np.cos(np.radians(ref.headings_deg)), np.sin(np.radians(ref.headings_deg))])
    np.testing.assert_allclose(np.sum(radial * tangent, axis=1), 0.0, atol=1e-12)
    assert np.all(radial[:, 0] * tangent[:, 1] - radial[:, 1] * tangent[:, 0] > 0)   # counter-clockwise
    # the default circle starts at the origin, heading along +y1 (the robot after a reset)
    np.testing.assert_allclose(circle_path(80.0).start_state, [0.0, 0.0, 0.0], atol=1e-12)


def test_line_and_polyline_resampling():
    ref = line_path(25.0, direction_deg=90.0, spacing_mm=10.0)
    np.testing.assert_allclose(ref.waypoints, [[0, 0], [0, 25 / 3], [0, 50 / 3], [0, 25]], atol=1e-12)
    np.testing.assert_allclose(ref.headings_deg, 90.0)
    square = polyline_path([[0, 0], [10, 0], [10, 0], [10, 10]], spacing_mm=4.0)
    assert square.n_steps == 5
    # equal steps of arc length (the corner's chord is shorter)
    np.testing.assert_allclose(square.waypoints, [[0, 0], [4, 0], [8, 0], [10, 2], [10, 6], [10, 10]], atol=1e-12)
    np.testing.assert_allclose(square.headings_deg, [0, 0, 0, 90, 90, 90])
    with pytest.raises(ValueError, match="two distinct points"):
        polyline_path([[1, 1], [1, 1]])
    with pytest.raises(ValueError, match="spacing_mm must be a finite number > 0"):
        line_path(10.0, spacing_mm=0.0)


def test_tracking_errors_against_known_offsets():
    ref = line_path(30.0, spacing_mm=10.0)
    states = np.column_stack([ref.waypoints, np.zeros(4)])
    zero = tracking_errors(states, ref)
    assert zero["position_max_mm"] == 0 and zero["cross_track_max_mm"] == 0 and zero["heading_max_deg"] == 0
    e = tracking_errors(states + [0.0, 2.0, 10.0], ref)     # 2 mm to the side of every waypoint
    assert e["position_rms_mm"] == pytest.approx(2.0) and e["cross_track_rms_mm"] == pytest.approx(2.0)
    assert e["heading_rms_deg"] == pytest.approx(10.0)
    np.testing.assert_allclose(distance_to_curve([[5, 3], [-3, 4], [40, 0]], ref.curve), [3, 5, 10])
    behind = tracking_errors(states - [[0, 0, 0], [3, 0, 0], [3, 0, 0], [3, 0, 0]], ref)   # 3 mm late, on the line
    assert behind["position_rms_mm"] == pytest.approx(3.0) and behind["cross_track_max_mm"] == 0


# ----------------------------------------------------------------------------------------------
# points files

def test_a_points_file_reads_in_mm_ignoring_comments_and_extra_columns(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("# a square\nlabel,y2_mm,y1_mm\na,0,0\n\nb,0,10.5\nc,10,10.5\n")
    np.testing.assert_array_equal(read_points_csv(f), [[0, 0], [10.5, 0], [10.5, 10]])


@pytest.mark.parametrize("text, fragment", [
    ("", "empty points file"),
    ("x,y\n0,0\n1,1\n", "p.csv:1: header ['x', 'y'] lacks column(s) ['y1_mm', 'y2_mm']"),
    ("y1_mm,y2_mm\n0,0\n1,abc\n", "p.csv:3: column y2_mm: 'abc' is not a number"),
    ("y1_mm,y2_mm\n0,0\nnan,1\n", "p.csv:3: column y1_mm: 'nan' is not finite"),
    ("y1_mm,y2_mm\n0,0\n1\n", "p.csv:3: 1 fields, the header has 2"),
    ("y1_mm,y2_mm\n0,0\n0,0\n", "2 point(s), 1 distinct; a path needs at least two distinct points"),
])
def test_a_malformed_points_file_is_a_data_error_naming_the_line(tmp_path, text, fragment):
    f = tmp_path / "p.csv"
    f.write_text(text)
    with pytest.raises(DataError) as info:
        read_points_csv(f)
    assert fragment in str(info.value)


def test_a_missing_points_file_is_a_data_error(tmp_path):
    with pytest.raises(DataError, match="no such points file"):
        read_points_csv(tmp_path / "nope.csv")


def test_candidates_cover_the_box_with_its_corners_and_are_seeded():
    c = candidate_inputs(2.0, 20.0, grid=3, samples=7, seed=5)
    assert len(c) == 16 and c.min() >= 2.0 and c.max() <= 20.0
    for corner in ([2, 2], [2, 20], [20, 2], [20, 20]):
        assert any(np.all(c == corner, axis=1))
    np.testing.assert_array_equal(c, candidate_inputs(2.0, 20.0, grid=3, samples=7, seed=5))
    with pytest.raises(ValueError, match="grid"):
        candidate_inputs(0, 30, grid=1)


def test_a_path_of_more_waypoints_than_the_limit_names_its_length_and_the_limit():
    """Issue 30: ``--radius 1e12`` said only "out of memory" (6e11 waypoints were being allocated)."""
    from learning.planning import MAX_WAYPOINTS
    with pytest.raises(ValueError, match=r"the circle path is 6\.28319e\+12 mm long: 6\.28319e\+11 waypoints at a "
                                         r"spacing of 10 mm, more than the limit of 100,000"):
        circle_path(1e12)
    with pytest.raises(ValueError, match=r"the line path is 1e\+300 mm long: 1e\+299 waypoints"):
        line_path(1e300)
    with pytest.raises(ValueError, match=r"the points path is 1e\+07 mm long"):
        polyline_path([[0.0, 0.0], [1e7, 0.0]])
    assert MAX_WAYPOINTS == 100_000
    assert len(line_path((MAX_WAYPOINTS - 1) * 10.0).waypoints) == MAX_WAYPOINTS  # the limit itself is allowed
