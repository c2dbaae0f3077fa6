"""softsim.apps.control.plant: the robot in mm and degrees, and the oracle's table of simulated steps."""
import numpy as np
import pytest

from softsim.apps.experiment.robots import make_robot
from softsim.apps.control.plant import RobotPlant, invariance_error, simulate_step_table
from softsim.apps.experiment.fake_robot import FakeInchworm


def test_the_plant_speaks_mm_and_degrees_to_a_robot_in_metres_and_radians():
    plant = RobotPlant({"factory": "fake"}, make_robot)
    np.testing.assert_allclose(plant.reset([10.0, -5.0, 30.0]), [10.0, -5.0, 30.0], atol=1e-12)
    np.testing.assert_allclose(plant.robot.state(), [0.010, -0.005, np.radians(30.0)], atol=1e-15)
    twin = FakeInchworm()
    twin.reset(0.010, -0.005, np.radians(30.0))
    truth = twin.step(0.012, 0.020).state
    after = plant.step([12.0, 20.0])
    np.testing.assert_allclose(after, [truth[0] * 1e3, truth[1] * 1e3, np.degrees(truth[2])], atol=1e-9)
    assert plant.steps == 1


def test_the_oracle_table_predicts_every_candidate_from_any_state_as_the_robot_does():
    plant = RobotPlant({"factory": "fake"}, make_robot)
    candidates = np.array([[0.0, 0.0], [5.0, 25.0], [30.0, 10.0], [17.5, 17.5]])
    table, info = simulate_step_table(plant, candidates)
    assert info["simulated_steps"] == 4 and info["wall_s"] >= 0
    for pose in ([0.0, 0.0, 0.0], [120.0, -40.0, 135.0], [-7.0, 3.0, -170.0]):
        for u in candidates:
            plant.reset(pose)
            measured = plant.step(u)
            np.testing.assert_allclose(table(np.array([pose]), u[None])[0], measured, atol=1e-9)


def test_the_fake_robots_step_does_not_depend_on_where_it_starts():
    error = invariance_error(RobotPlant({"factory": "fake"}, make_robot), [8.0, 21.0],
                             [[0, 0, 0], [50.0, 20.0, 90.0], [-30.0, 10.0, -120.0]])
    assert error["position_mm"] < 1e-9 and error["angle_deg"] < 1e-9


def test_an_unreachable_pull_is_the_robots_actuation_error():
    from softsim.errors import ActuationError

    plant = RobotPlant({"factory": "fake"}, make_robot)
    plant.reset([0.0, 0.0, 0.0])
    with pytest.raises(ActuationError, match="outside"):
        plant.step([60.0, 0.0])


@pytest.mark.slow
def test_the_inchworms_gait_step_is_rigid_invariant_to_the_solver_tolerance():
    """The oracle's premise on the FEM robot: a step's body-frame motion is the same from any pose."""
    plant = RobotPlant({"factory": "inchworm"}, make_robot)
    error = invariance_error(plant, [12.0, 25.0], [[0, 0, 0], [50.0, -20.0, 57.3], [100.0, 300.0, -143.2]])
    assert error["position_mm"] < 1e-4 and error["angle_deg"] < 1e-4
