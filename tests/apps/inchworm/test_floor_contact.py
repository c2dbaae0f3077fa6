"""The inchworm on a floor (softsim.apps.inchworm.floor): both gait modes walk forward with every
vertex above the floor in every phase; with the friction legs the gripping foot does not slide
(by more than the friction's ε) and the largest pull is reached."""
import numpy as np
import pytest

from softsim.apps.inchworm import warm_start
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
    # friction legs: up to ~1.3x the pull (the feet stand on their outer edges, whose chord
    # shortens by more than the bottom cables)
    assert 5 * MM < d[0] < 15 * MM, f"{mode}: stride {d[0] / MM:.2f} mm for a 10 mm pull"
    assert abs(d[1]) < 0.05 * MM and abs(np.degrees(d[2])) < 0.1


def _loaded(robot, x, vertices):
    """Those of ``vertices`` within d̂ of the floor at x: the ones the floor pushes on."""
    return vertices[x[vertices, 2] < robot.contact.activation_distance]


def test_the_gripping_front_foot_does_not_slide_during_the_pull(walked):
    """Every vertex of the front foot that stands on the floor at the start and at the end of the
    pull moved along the floor by less than the friction's ε: the smoothed static friction's
    bound, a contact whose tangential load F_t is below μλ settles at the slip
    y = ε(1 − √(1 − F_t/μλ)) ≤ ε (:mod:`softsim.contact.friction`), with λ lagged at the pulled
    state (a lagged iteration). With the fixed boxes the front foot is held exactly. (The foot's
    lifted vertices do move, by up to 2.5 mm: the foot pitches nose-down about the edge it
    stands on.)"""
    mode, robot, _, _, result = walked
    frames = result.info["frames"]
    x0, x1 = frames["fix_front"], frames["pull"]
    legs = robot.front.vertices
    standing = np.intersect1d(_loaded(robot, x0, legs), _loaded(robot, x1, legs))
    assert len(standing), f"{mode}: the front foot does not stand on the floor in the pull"
    slip = np.linalg.norm(x1[standing, :2] - x0[standing, :2], axis=1)
    bound = robot.friction.slip_displacement if mode == "friction" else 1e-12
    assert slip.max() < bound, f"{mode}: the front foot slid {slip.max() / MM:.4f} mm (bound {bound / MM:.4f} mm)"


def test_the_friction_legs_reach_the_largest_pull():
    """(30, 30) mm, the largest regression input, with the friction legs: the step ends on the
    floor (every vertex above it), walking straight ahead. The stride is longer than the pull:
    the feet stand on their outer edges, so the chord between them shortens by more than the
    bottom cables. It used to fail: the re-lagged
    solves' Newton steps along the free rigid slide were unbounded (see ``Friction.max_slip_step``)."""
    robot = FloorInchworm(floor=FloorParams(contact_mode="friction"), target_tets=600)
    before = robot.state()
    result = robot.step(30 * MM, 30 * MM, record=True)
    d = result.state - before
    for phase, x in result.info["frames"].items():
        assert x[:, 2].min() > 0, f"{phase}: a vertex below the floor"
    assert 25 * MM < d[0] < 45 * MM, f"stride {d[0] / MM:.2f} mm for a 30 mm pull"
    assert abs(d[1]) < 0.05 * MM and abs(np.degrees(d[2])) < 0.1


def test_a_warm_started_floor_step_lands_where_the_cold_one_does(tmp_path, monkeypatch):
    """Fixed boxes on the floor, (10, 20) mm: started from the floor library (a 2 × 2 grid here,
    built into a temporary cache and loaded back by a second robot) every phase converges from
    its guess, the pull in fewer Newton iterations and the step in no more, to the state of the
    cold step within 0.1 mm and 0.5° (measured: 0.02 mm, 0.06 mm, 0.17°; pull 8 against 10,
    step 31 against 31: the 2 × 2 grid's switch guess is poor, and the line search's
    second-order correction took one iteration off the cold pull, 32 before). They differ by
    where friction is lagged, not by the solver: a warm phase lags the dragging foot's normal
    forces at its guess, near the phase's end, a cold one at its start."""
    monkeypatch.setattr(warm_start, "cache_path", lambda key: tmp_path / f"{key}.npz")
    floor = FloorParams(contact_mode="fixed-box", warm_start=True, warm_start_grid=2)
    cold = FloorInchworm(floor=FloorParams(contact_mode="fixed-box"), target_tets=600)
    before = cold.state()
    reference = cold.step(10 * MM, 20 * MM)
    built = FloorInchworm(floor=floor, target_tets=600)
    built.step(5 * MM, 5 * MM)
    assert built.library_source == "built" and len(list(tmp_path.iterdir())) == 1
    warm = FloorInchworm(floor=floor, target_tets=600)
    result = warm.step(10 * MM, 20 * MM)
    assert warm.library_source == str(next(tmp_path.iterdir()))
    for phase in ("pull", "switch", "release"):
        assert result.info["phases"][phase]["warm_start"] is True, phase
    assert result.info["phases"]["pull"]["iterations"] < reference.info["phases"]["pull"]["iterations"]
    assert result.info["newton_iterations"] <= reference.info["newton_iterations"]
    d_cold, d_warm = reference.state - before, result.state - before
    scale = np.array([MM, MM, np.radians(1.0)])
    assert np.all(np.abs(d_warm - d_cold) <= [0.1 * MM, 0.1 * MM, np.radians(0.5)]), (d_cold / scale, d_warm / scale)


def test_bad_floor_settings_are_refused():
    with pytest.raises(ValueError, match="contact_mode must be one of"):
        FloorParams(contact_mode="magnets")
