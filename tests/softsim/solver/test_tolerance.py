"""The solver's documented tolerances are reachable: on a small load the relative residual
falls below 1e-10 (the unknowns are displacements, so round-off in the absolute positions —
ε × 0.1 m — does not set a floor of ~1e-10), and a tolerance below the round-off floor of the
elastic forces counts as converged at that floor instead of failing."""
import json

import numpy as np
import pytest

from softsim.actuators import Cable
from softsim.assets import softrobots_asset
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.material import Material
from softsim.mesh import load_mesh
from softsim.scene import Scene
from softsim.units import MM


def finger(tolerance):
    mesh = load_mesh(softrobots_asset("finger.vtk"), units="mm")
    points = np.array(json.loads(softrobots_asset("finger_cable.json").read_text()), float) * MM
    scene = Scene(SoftBody(mesh, Material(600e3, 0.45, 1070.0)), tolerance=tolerance, max_load_halvings=0)
    scene.add(FixedBox(np.array([-15, 0, 0]) * MM, np.array([5, 10, 15]) * MM))
    cable = scene.add(Cable(points, pull_point=np.array([0, 12.5, 2.5]) * MM))
    return scene, cable


@pytest.mark.parametrize("shortening", [1e-6, 1e-5])
def test_tolerance_1e_10_is_reached_on_a_small_pull(shortening):
    """SoftRobots' finger pulled by 1 µm / 10 µm: it once stalled at a relative residual of
    1.3e-10 (30 iterations, then load stepping at full load)."""
    scene, cable = finger(1e-10)
    cable.set_shortening(shortening)
    result = scene.solve_static()
    assert result.converged and result.residual_history[-1] <= 1e-10
    assert result.load_steps <= 1 and result.iterations <= 5
    assert cable.shortening == pytest.approx(shortening, rel=1e-8)


def test_a_tolerance_below_round_off_converges_at_the_round_off_floor():
    from softsim.solver.newton import roundoff_force
    scene, cable = finger(1e-16)
    cable.set_shortening(1e-5)
    result = scene.solve_static()
    problem = scene.static_solver.newton.problem
    terms, constraints, fixed = problem.setup()
    _, g, _, _, _ = problem.evaluate(scene.body.displacements)   # at full precision
    d, v = constraints[0].jacobian(scene.positions)
    g[d] += cable.tension * v
    free = np.ones(g.size, bool)
    for f in fixed:
        free[(3 * f.vertices[:, None] + np.arange(3)).ravel()] = False
    floor = roundoff_force(scene.body)
    assert result.converged and result.iterations <= 6
    assert np.linalg.norm(g[free]) <= floor
    assert 1e-14 < floor < 1e-11       # N: ε × the stress terms that cancel, for this 389-tet finger
