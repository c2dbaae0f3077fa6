"""A warm-started friction-leg phase solves with the exact Hessian (FloorParams.warm_start_hessian
default): from the library's guess, λ lagged there can leave only two contacts carrying friction,
the exact Hessian is then indefinite, and the per-element projection of ``"auto"`` stiffened the
body's rigid drift (18 of a pull's 25 Newton iterations creeping ~17 µm each, 3,344 tets). The
exact solve must end where the projected one does (the same equilibrium, to a tenth of the
friction's ε = 30 µm: a body that slides has a nearly singular mode, and the solver's tolerance
leaves it µm apart; measured 1.8 µm on the 2,076-tet robot with a 2 × 2 library). Slow: the
robots build their libraries (4 cold steps) in a temporary cache, about a minute."""
import numpy as np
import pytest

from softsim.apps.inchworm import InchwormParams, warm_start
from softsim.apps.inchworm.floor import FloorInchworm, FloorParams
from softsim.units import MM

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    cache = tmp_path_factory.mktemp("floor_cache")
    patch = pytest.MonkeyPatch()
    patch.setattr(warm_start, "cache_path", lambda key: cache / f"{key}.npz")
    try:
        params = InchwormParams(target_tets=600)
        made = {h: FloorInchworm(params, FloorParams(contact_mode="friction", warm_start=True, warm_start_grid=2,
                                                     warm_start_hessian=h)) for h in (None, "auto")}
        steps = {h: r.step(15.2 * MM, 18.2 * MM) for h, r in made.items()}
    finally:
        patch.undo()
    return made, steps


def test_the_friction_legs_warm_phases_use_the_exact_hessian(robots):
    made, steps = robots
    pull = steps[None].info["phases"]["pull"]
    assert pull["warm_start"] is True
    assert pull["projected"] == 0                                  # never projected, never shifted
    assert steps["auto"].info["phases"]["pull"]["projected"] > 0   # the projection it replaces


def test_the_exact_warm_solve_ends_where_the_projected_one_does(robots):
    made, steps = robots
    x, y = made[None].body.positions, made["auto"].body.positions
    eps = made[None].friction.slip_displacement
    assert np.abs(x - y).max() < 0.1 * eps
    (y1, y2, theta), (z1, z2, phi) = steps[None].state, steps["auto"].state
    assert abs(y1 - z1) < 0.1 * eps and abs(y2 - z2) < 0.1 * eps
    assert abs(theta - phi) < 1e-4                                 # rad; measured 1.8e-5
