"""softsim.apps.robot: every robot the stages drive is a declared Robot, read through one mm/deg adapter."""
import numpy as np
import pytest

from softsim.apps.experiment import robots
from softsim.apps.experiment.fake_robot import FakeInchworm
from softsim.apps.inchworm import Inchworm
from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
from softsim.apps.robot import MmDegRobot, Robot, RobotStateError, pose_to_mm_deg, pose_to_si
from softsim.errors import ActuationError
from softsim.state import checkpoint_difference
from softsim.units import MM


class _NoCheckpoints:
    """Steps and reads its pose, but cannot be checkpointed: not a Robot."""

    def reset(self, y1=0.0, y2=0.0, theta=0.0):
        pass

    def state(self):
        return np.zeros(3)

    def step(self, l1, l2):
        return None


class _Broken(FakeInchworm):
    """A robot whose state goes bad after its first step."""

    def step(self, l1, l2):
        result = super().step(l1, l2)
        result.state[2] = np.nan
        return result


@pytest.mark.parametrize("robot_class", [Inchworm, FloorInchworm, FakeInchworm])
def test_the_inchworm_the_floor_robot_and_the_fake_robot_are_robots(robot_class):
    assert issubclass(robot_class, Robot)


def test_a_robot_without_checkpoints_is_refused_by_name():
    assert not isinstance(_NoCheckpoints(), Robot)
    with pytest.raises(TypeError, match="_NoCheckpoints is not a softsim.apps.robot.Robot: it has no "
                                        "get_checkpoint, set_checkpoint"):
        MmDegRobot(_NoCheckpoints())
    with pytest.raises(TypeError, match="already an MmDegRobot"):   # it has every method, in other units
        MmDegRobot(MmDegRobot(FakeInchworm()))


def test_every_registered_factory_returns_a_robot_and_a_non_robot_is_refused(monkeypatch):
    assert isinstance(robots.make_robot({"factory": "fake"}), Robot)
    assert set(robots.ROBOT_FACTORIES) >= {"inchworm", "fake"}
    monkeypatch.setitem(robots.ROBOT_FACTORIES, "toy", lambda settings: _NoCheckpoints())
    with pytest.raises(TypeError, match="robot factory 'toy' returned a _NoCheckpoints, which is not a "
                                        "softsim.apps.robot.Robot: it has no get_checkpoint, set_checkpoint"):
        robots.make_robot({"factory": "toy"})


def test_pose_conversions_are_the_units_modules_and_wrap_the_heading():
    assert pose_to_si(10.0, -5.0, 90.0) == pytest.approx((0.010, -0.005, np.pi / 2), abs=1e-15)
    np.testing.assert_allclose(pose_to_mm_deg([0.010, -0.005, np.radians(190.0)]), [10.0, -5.0, -170.0],
                               atol=1e-12)
    with pytest.raises(RobotStateError, match="expected 3 finite numbers"):
        pose_to_mm_deg([0.0, np.inf, 0.0])
    with pytest.raises(RobotStateError, match="invalid state"):
        pose_to_mm_deg([0.0, 0.0])


def test_the_fake_robot_through_the_adapter_reads_its_si_state_in_mm_and_degrees():
    driven = MmDegRobot(FakeInchworm())
    np.testing.assert_allclose(driven.reset(10.0, -5.0, 190.0), [10.0, -5.0, -170.0], atol=1e-12)
    np.testing.assert_allclose(driven.robot.state(), [0.010, -0.005, np.radians(190.0)], atol=1e-15)
    twin = FakeInchworm()
    twin.reset(0.010, -0.005, np.radians(190.0))
    truth = twin.step(0.012, 0.020).state
    after = driven.step(12.0, 20.0)
    np.testing.assert_allclose(after, [truth[0] * 1e3, truth[1] * 1e3, np.degrees(truth[2])], atol=1e-9)
    np.testing.assert_array_equal(after, driven.state())
    np.testing.assert_array_equal(after, pose_to_mm_deg(driven.robot.state()))
    with pytest.raises(ActuationError, match="outside"):  # the robot's own errors pass through
        driven.step(60.0, 0.0)


def test_the_adapters_checkpoints_are_the_robots_and_resume_bit_for_bit():
    driven = MmDegRobot(FakeInchworm())
    driven.reset(1.0, 2.0, 3.0)
    driven.step(10.0, 25.0)
    saved = driven.get_checkpoint()
    assert checkpoint_difference(saved, driven.robot.get_checkpoint()) is None
    first = driven.step(7.0, 3.0)
    driven.set_checkpoint(saved)
    np.testing.assert_array_equal(driven.step(7.0, 3.0), first)


def test_a_robot_that_returns_a_bad_state_is_named():
    driven = MmDegRobot(_Broken())
    driven.reset(0.0, 0.0, 0.0)
    with pytest.raises(RobotStateError, match="invalid state"):
        driven.step(10.0, 10.0)


def _behaves_as_a_robot(robot, pull_mm=(12.0, 18.0)):
    """The protocol's promises on a FEM robot: reset to a pose, a step's state in mm/deg equal to
    its SI state, and a checkpoint that restores the same next step bit for bit."""
    driven = MmDegRobot(robot)
    start = driven.reset(10.0, -5.0, 30.0)
    np.testing.assert_allclose(start[:2], [10.0, -5.0], atol=0.5)   # the floor robot settles
    assert abs(start[2] - 30.0) < 0.5
    driven.step(5.0, 9.0)
    saved = driven.get_checkpoint()
    after = driven.step(*pull_mm)
    np.testing.assert_array_equal(after, pose_to_mm_deg(robot.state()))
    assert np.hypot(*(after[:2] - start[:2])) > 1.0                 # it walked
    driven.set_checkpoint(saved)
    assert checkpoint_difference(saved, driven.get_checkpoint()) is None
    np.testing.assert_array_equal(driven.step(*pull_mm), after)


def test_the_inchworm_keeps_the_robot_protocols_promises():
    from softsim.apps.inchworm import InchwormParams

    _behaves_as_a_robot(Inchworm(InchwormParams(target_tets=2000, warm_start_grid=3)))
    robot = robots.make_robot({"factory": "inchworm", "target_tets": 2000, "params": {"warm_start_grid": 3}})
    assert isinstance(robot, Robot) and isinstance(robot, Inchworm)
    with pytest.raises(ActuationError):
        robot.step(31 * MM, 0.0)


@pytest.fixture(scope="module")
def floor_robot():
    """The fixed-box robot on the floor, built by its factory (``[robot] factory = "inchworm-floor"``)."""
    robot = robots.make_robot({"factory": "inchworm-floor", "target_tets": 600})
    assert isinstance(robot, FloorInchworm) and robot.floor_params == FloorParams(contact_mode="fixed-box")
    assert robot.params.gravity and robot.params.hessian == "auto"
    return robot


def test_the_floor_robot_resumes_bit_for_bit(floor_robot):
    """Its next step starts from the body's displacements (no re-placing as without floor): the
    checkpoint's SimState records them (``state__displacements``) and the restore puts them back
    bit for bit (a restore from the positions alone was ~1e-13 mm off)."""
    assert "state__displacements" in floor_robot.get_checkpoint()
    _behaves_as_a_robot(floor_robot)


def test_the_recipes_own_robot_runs_through_the_registry_the_collector_and_the_plant(tmp_path):
    """docs/recipes/robot.md's python block, run as a user would (a fresh process, an empty folder)."""
    import re
    import subprocess
    import sys
    from pathlib import Path

    recipe = (Path(__file__).resolve().parents[2] / "docs" / "recipes" / "robot.md").read_text()
    (code,) = re.findall(r"^```python\n(.*?)^```", recipe, re.S | re.M)
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "unicycle_data" / "unicycle.csv").exists()
    assert "unicycle.csv 50" in done.stdout
