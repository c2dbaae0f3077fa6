"""The inchworm robot's gait, as the paper describes it (quasi-static mode, coarse mesh)."""
import numpy as np
import pytest

from softsim.errors import ActuationError
from softsim.apps.inchworm import Inchworm, InchwormParams
from softsim.units import MM


@pytest.fixture(scope="module")
def robot():
    return Inchworm(InchwormParams(target_tets=2000, warm_start_grid=3))


def delta(robot, l1_mm, l2_mm, pose=(0.0, 0.0, 0.0)):
    robot.reset(*pose)
    s0 = robot.state()
    result = robot.step(l1_mm * MM, l2_mm * MM)
    d = result.state - s0
    d[2] = (d[2] + np.pi) % (2 * np.pi) - np.pi
    return d, result


def test_reset_places_the_body_at_the_requested_pose(robot):
    robot.reset(0.05, -0.02, np.deg2rad(30))
    assert np.allclose(robot.state(), [0.05, -0.02, np.deg2rad(30)], atol=1e-12)


def test_no_pull_no_motion(robot):
    d, _ = delta(robot, 0, 0)
    assert np.abs(d).max() < 1e-12


def test_equal_pulls_walk_straight_forward_in_proportion(robot):
    d10, _ = delta(robot, 10, 10)
    d20, _ = delta(robot, 20, 20)
    assert d10[0] > 5 * MM and d20[0] > d10[0]
    assert 1.6 < d20[0] / d10[0] < 2.4, "forward motion roughly proportional to the shortening"
    assert abs(d20[1]) < 1e-4 * MM and abs(d20[2]) < 1e-6, "symmetric body: no drift, no turn"


def test_unequal_pulls_turn_mirror_symmetrically_and_more_with_the_difference(robot):
    d_a, _ = delta(robot, 20, 10)
    d_b, _ = delta(robot, 10, 20)
    d_c, _ = delta(robot, 25, 5)
    assert d_a[2] * d_b[2] < 0, "l1 > l2 and l1 < l2 turn opposite ways"
    # mirror images up to the solver tolerance (relative residual 1e-6)
    assert abs(d_a[2] + d_b[2]) < 1e-5 and abs(d_a[1] + d_b[1]) < 1e-4 * MM and abs(d_a[0] - d_b[0]) < 1e-4 * MM
    assert abs(d_c[2]) > abs(d_a[2]) > 0


def test_motion_is_invariant_to_the_start_pose(robot):
    d0, _ = delta(robot, 22, 9)
    theta = np.deg2rad(70)
    d1, _ = delta(robot, 22, 9, pose=(0.1, 0.2, theta))
    c, s = np.cos(theta), np.sin(theta)
    body_frame = np.array([c * d1[0] + s * d1[1], -s * d1[0] + c * d1[1]])
    assert np.allclose(body_frame, d0[:2], atol=1e-4 * MM) and abs(d1[2] - d0[2]) < 1e-5


def test_rest_shape_recovered_and_phases_reported(robot):
    _, result = delta(robot, 30, 17)
    assert result.info["rest_shape_error"] < 1e-9
    assert set(result.info["phases"]) == {"pull", "switch", "release"}
    assert all(t > 0 for t in result.info["tensions"]) and result.info["newton_iterations"] >= 1
    assert np.allclose(result.info["shortenings"], [30 * MM, 17 * MM], atol=1e-6 * 0.12)


def test_bad_inputs_raise_actuation_error_and_leave_the_robot_unchanged(robot):
    robot.reset()
    before = robot.body.positions
    for l1, l2 in ((31, 0), (-1, 5), (np.nan, 0)):
        with pytest.raises(ActuationError):
            robot.step(l1 * MM, l2 * MM)
        assert np.array_equal(robot.body.positions, before)


def test_checkpoint_resumes_bit_for_bit(robot):
    robot.reset()
    robot.step(12 * MM, 18 * MM)
    checkpoint = robot.get_checkpoint()
    a = robot.step(25 * MM, 3 * MM).state
    robot.set_checkpoint(checkpoint)
    b = robot.step(25 * MM, 3 * MM).state
    assert np.array_equal(a, b)


def test_first_step_after_a_checkpoint_restore_builds_its_warm_start_library_in_place():
    """A fresh robot restored to a moved pose must pull from there (its warm-start library is built
    lazily at the origin and must not leave the fixed boxes behind)."""
    a = Inchworm(InchwormParams(target_tets=2000, warm_start_grid=3))
    a.step(20 * MM, 25 * MM)
    checkpoint = a.get_checkpoint()
    expected = a.step(24 * MM, 20 * MM).state
    b = Inchworm(InchwormParams(target_tets=2000, warm_start_grid=3))
    b.set_checkpoint(checkpoint)
    assert np.array_equal(b.step(24 * MM, 20 * MM).state, expected)


def test_a_checkpoint_is_the_scene_state_and_control_and_restores_to_equal_values(tmp_path):
    """The checkpoint is the scene's SimState + Control as plain arrays (an NPZ without pickle);
    a fresh robot restored from it has an equal state and control, and its next step gives the
    same positions, multipliers and controls bit for bit."""
    from softsim.state import Control, SimState

    a = Inchworm(InchwormParams(target_tets=2000, warm_start_grid=3))
    a.step(20 * MM, 25 * MM)
    np.savez(tmp_path / "ck.npz", **a.get_checkpoint())
    with np.load(tmp_path / "ck.npz", allow_pickle=False) as z:
        checkpoint = {k: z[k] for k in z.files}
    assert SimState.from_arrays(checkpoint) == a.scene.state()
    assert Control.from_arrays(checkpoint) == a.scene.control()
    assert min(a.scene.state().multipliers.values()) > 0          # the pull's tensions are state too
    b = Inchworm(InchwormParams(target_tets=2000, warm_start_grid=3))
    b.set_checkpoint(checkpoint)
    assert b.scene.state() == a.scene.state() and b.scene.control() == a.scene.control()
    assert b.scene.control("committed") == a.scene.control("committed")
    a.step(24 * MM, 20 * MM)
    b.step(24 * MM, 20 * MM)
    assert b.scene.state() == a.scene.state() and b.scene.control() == a.scene.control()
    with pytest.raises(ValueError, match="no simulation state"):
        b.set_checkpoint({"positions": checkpoint["state__positions"]})


def test_a_dynamic_robots_checkpoint_holds_velocities_and_time():
    params = InchwormParams(target_tets=2000, mode="dynamic", dt=0.01, phase_duration=0.02)
    a = Inchworm(params)
    a.step(15 * MM, 10 * MM)
    checkpoint = a.get_checkpoint()
    assert checkpoint["state__time"] == pytest.approx(0.06) and checkpoint["state__velocities"].shape == (
        a.body.n_vertices, 3)
    b = Inchworm(params)
    b.set_checkpoint(checkpoint)
    assert b.scene.state() == a.scene.state() and b._dynamics.steps == a._dynamics.steps == 6
    a.step(5 * MM, 12 * MM)
    b.step(5 * MM, 12 * MM)
    assert b.scene.state() == a.scene.state() and b.scene.state().time == pytest.approx(0.12)


def test_a_failed_step_leaves_state_and_control_as_they_were(robot, monkeypatch):
    from softsim.errors import SolverDivergedError

    robot.reset()
    robot.step(10 * MM, 5 * MM)
    state, control = robot.scene.state(), robot.scene.control()

    def diverge(where="", options=None):
        raise SolverDivergedError("no convergence (test)", [])

    monkeypatch.setattr(robot.scene.static_solver, "solve", diverge)
    with pytest.raises(ActuationError, match="cannot reach"):
        robot.step(20 * MM, 20 * MM)
    assert robot.scene.state() == state and robot.scene.control() == control


def test_hundred_random_steps_stay_stable(robot):
    robot.reset()
    rng = np.random.default_rng(7)
    states = [robot.state()]
    for _ in range(100):
        result = robot.step(*rng.uniform(0, 30 * MM, 2))
        assert result.info["rest_shape_error"] < 1e-9
        states.append(result.state)
    states = np.array(states)
    assert np.all(np.isfinite(states))
    steps = np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1)
    assert steps.max() < 60 * MM, "no step moves the body more than half its length"
    assert np.allclose(robot.body.positions[:, 2], robot.mesh.vertices[:, 2], atol=1e-9), "stays on the floor"


def test_warm_start_does_not_change_the_motion(robot):
    """Without the warm-start library the release must cope with the foot being set down flat (a
    prescribed jump of the fixed rear box, load-stepped) — and land in the same place."""
    cold = Inchworm(InchwormParams(target_tets=2000, warm_start=False))
    d_warm, _ = delta(robot, 24, 27)
    d_cold, result = delta(cold, 24, 27)
    assert np.allclose(d_warm, d_cold, atol=1e-4 * MM), (d_warm, d_cold)
    assert result.info["rest_shape_error"] < 1e-9
