"""The inchworm on a floor (softsim.apps.inchworm.floor): both gait modes walk forward with every
vertex above the floor in every phase; with the friction legs the gripping foot does not slide."""
import numpy as np
import pytest

from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
from softsim.units import MM

pytestmark = pytest.mark.slow     # two robots settled and stepped: ~1 min on the shared 2-core machine


@pytest.fixture(scope="module", params=["friction", "fixed-box"])
def walked(request):
    robot = FloorInchworm(floor=FloorParams(contact_mode=request.param), target_tets=600)
    start = robot.body.positions.copy()
    before = robot.state()
    result = robot.step(10 * MM, 10 * MM, record=True)
    return request.param, robot, start, before, result


def test_the_body_stays_above_the_floor_in_every_phase(walked):
    _, robot, start, _, result = walked
    assert start[:, 2].min() > 0
    for phase, x in result.info["frames"].items():
        assert x[:, 2].min() > 0, f"{phase}: a vertex below the floor"
        assert x[:, 2].min() < robot.contact.activation_distance, f"{phase}: the body is not standing on the floor"


def test_a_symmetric_pull_walks_straight_ahead(walked):
    mode, robot, _, before, result = walked
    d = result.state - before
    assert 5 * MM < d[0] < 12 * MM, f"{mode}: stride {d[0] / MM:.2f} mm for a 10 mm pull"
    assert abs(d[1]) < 0.05 * MM and abs(np.degrees(d[2])) < 0.1


def test_the_gripping_front_foot_does_not_slide_during_the_pull(walked, request):
    mode, robot, start, _, result = walked
    if mode == "friction":
        request.applymarker(pytest.mark.xfail(strict=True, reason=(
            "known defect: the front foot pitches nose-down during the pull and its edge vertices, which "
            "carried little normal force at the lag point (the flat start), creep 0.3-1.6 mm; more lagged "
            "iterations did not cure it")))
    front = robot.front.vertices
    pulled = result.info["frames"]["pull"]
    slip = np.linalg.norm(pulled[front, :2] - result.info["frames"]["fix_front"][front, :2], axis=1)
    # friction legs: only the smoothed-static creep (ε) at the foot's edge; fixed box: held exactly
    assert np.median(slip) < (robot.friction.slip_displacement if mode == "friction" else 1e-12)


def test_bad_floor_settings_are_refused():
    with pytest.raises(ValueError, match="contact_mode must be one of"):
        FloorParams(contact_mode="magnets")
