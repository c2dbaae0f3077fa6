"""Cable actuator: geometry derivatives, displacement and force control, slack, bad input.

The finger tests use SoftRobots' finger (E = 600 kPa, ν = 0.45, its cable path and fixed box)."""
import json

import numpy as np
import pytest

from softsim.actuators import Cable, embed_points
from softsim.assets import softrobots_asset
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.errors import ActuationError
from softsim.forces import PointLoad
from softsim.material import Material
from softsim.mesh import beam_mesh, load_mesh
from softsim.scene import Scene
from softsim.units import MM


def _asset(name):
    return softrobots_asset(name)  # shipped with the package: never skipped


def finger_scene():
    mesh = load_mesh(_asset("finger.vtk"), units="mm")
    points = np.array(json.loads(_asset("finger_cable.json").read_text()), float) * MM
    scene = Scene(SoftBody(mesh, Material(600e3, 0.45, 1070.0)))
    scene.add(FixedBox(np.array([-15, 0, 0]) * MM, np.array([5, 10, 15]) * MM))
    cable = scene.add(Cable(points, pull_point=np.array([0, 12.5, 2.5]) * MM))
    tip = mesh.select_box(np.array([-103.4, -1, -1]) * MM, np.array([-103.3, 16, 16]) * MM)
    return scene, cable, tip


@pytest.fixture(scope="module")
def beam_cable():
    mesh = beam_mesh(0.1, 0.02, 0.02, 10, 2)
    body = SoftBody(mesh, Material(1e5, 0.4))
    scene = Scene(body)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    pts = np.column_stack([np.linspace(0.095, 0.005, 7), np.full(7, 0.006), np.full(7, -0.006)])
    cable = scene.add(Cable(pts, name="c"))
    return scene, cable


def test_length_gradient_and_hessian_match_finite_differences(beam_cable):
    scene, cable = beam_cable
    geo = cable._geometry
    rng = np.random.default_rng(1)
    x = scene.body.rest_positions + 1e-3 * rng.standard_normal(scene.body.rest_positions.shape)
    dofs, g = geo.gradient(x)
    H = geo.hessian(x)
    h = 1e-7
    g_fd = np.zeros(len(dofs))
    H_fd = np.zeros((len(dofs), len(dofs)))
    for i, d in enumerate(dofs):
        e = np.zeros(x.size)
        e[d] = h
        xp, xm = x + e.reshape(x.shape), x - e.reshape(x.shape)
        g_fd[i] = (geo.length(xp) - geo.length(xm)) / (2 * h)
        H_fd[:, i] = (geo.gradient(xp)[1] - geo.gradient(xm)[1]) / (2 * h)
    assert np.allclose(g, g_fd, rtol=1e-6, atol=1e-9)
    assert np.abs(H - H_fd).max() < 1e-6 * np.abs(H).max()
    assert np.allclose(H, H.T)
    assert not np.any(H[~geo.structure()]), "structure mask hides non-zero Hessian entries"


def test_finger_bends_monotonically_and_meets_the_shortening():
    scene, cable, tip = finger_scene()
    body_length = 103.366 * MM
    tips, tensions = [], []
    for d in (2.0, 5.0, 10.0, 15.0):
        cable.set_shortening(d * MM)
        scene.solve_static()
        assert abs(cable.shortening - d * MM) < 1e-6 * body_length
        tips.append(scene.body.positions[tip].mean(axis=0))
        tensions.append(cable.tension)
    tips = np.array(tips)
    assert np.all(np.diff(tips[:, 1]) > 0), "the tip must move monotonically towards the cable side (+y)"
    assert np.all(np.diff(tensions) > 0) and tensions[0] > 0


def test_force_control_reproduces_the_displacement_solution():
    scene, cable, tip = finger_scene()
    cable.set_shortening(8 * MM)
    scene.solve_static()
    tension, x_disp = cable.tension, scene.body.positions
    scene.body.positions = scene.body.rest_positions
    cable.set_tension(tension)
    scene.solve_static()
    assert cable.tension == tension
    assert abs(cable.shortening - 8 * MM) < 1e-6 * 103.366 * MM
    assert np.abs(scene.body.positions - x_disp).max() < 1e-6


def test_cable_goes_slack_instead_of_pushing():
    scene, cable, tip = finger_scene()
    # push the tip towards the cable side: the cable path shortens by itself
    scene.add(PointLoad(tip, (0.0, 0.05, 0.0)))
    cable.set_shortening(0.0)
    scene.solve_static()
    assert cable.tension == 0.0
    assert cable.shortening > 0, "the body shortened the cable path; a cable held at its rest length is slack"


def test_point_outside_the_body_is_rejected():
    mesh = beam_mesh(0.1, 0.02, 0.02, 5, 1)
    with pytest.raises(ActuationError, match="outside the body"):
        embed_points(mesh, np.array([[0.05, 0.0, 0.0], [0.05, 0.03, 0.0]]), what="cable point")
    scene = Scene(SoftBody(mesh, Material(1e5, 0.4)))
    with pytest.raises(ActuationError, match="cable point 1"):
        scene.add(Cable(np.array([[0.05, 0.0, 0.0], [0.2, 0.0, 0.0]])))


def test_impossible_pull_requests_raise_actuation_error(beam_cable):
    scene, cable = beam_cable
    with pytest.raises(ActuationError, match="outside the allowed range"):
        cable.set_shortening(cable.max_shortening * 1.01)
    with pytest.raises(ActuationError):
        cable.set_shortening(-1e-3)
    with pytest.raises(ActuationError):
        cable.set_tension(float("nan"))


def test_spread_eyelets_follow_rigid_motions_and_start_at_their_points():
    mesh = beam_mesh(0.1, 0.02, 0.02, 10, 2)
    scene = Scene(SoftBody(mesh, Material(1e5, 0.4)))
    pts = np.column_stack([np.linspace(0.095, 0.005, 7), np.full(7, 0.006), np.full(7, -0.006)])
    cable = scene.add(Cable(pts, eyelet_radius=0.008))
    geo = cable._geometry
    assert geo.A.shape[1] > 4 * 2, "a radius of 8 mm spreads each point over more than its tet"
    assert np.allclose(geo.points(mesh.vertices), pts, atol=1e-12)
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    moved = mesh.vertices @ R.T + [0.3, -0.1, 0.2]
    assert np.allclose(geo.points(moved), pts @ R.T + [0.3, -0.1, 0.2], atol=1e-12)
    assert abs(geo.length(moved) - cable.rest_length) < 1e-12
