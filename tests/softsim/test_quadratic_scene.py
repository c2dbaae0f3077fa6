"""A quadratic body in a scene: fixed boxes hold every node inside them (mid-edge nodes included),
gravity pulls with the body's weight ρ V g, point loads act on nodes, cables embedded with quadratic
shape functions pull, and both solvers (static, implicit Euler) run."""
import numpy as np
import pytest

from softsim import Cable, FixedBox, Gravity, Material, PointLoad, Scene, SoftBody, box_mesh
from softsim.mesh import to_quadratic
from softsim.solver import ImplicitEuler

RHO = 1070.0
LENGTH, WIDTH = 0.04, 0.01


@pytest.fixture(scope="module")
def quadratic_mesh():
    return to_quadratic(box_mesh(hi=(LENGTH, WIDTH, WIDTH), divisions=(4, 1, 1)))


def clamped_scene(mesh):
    scene = Scene(SoftBody(mesh, Material(600e3, 0.45, RHO)))
    box = scene.add(FixedBox(np.full(3, -1e-3), np.array([1e-4, WIDTH + 1e-3, WIDTH + 1e-3])))
    return scene, box


def test_a_fixed_box_holds_every_node_in_it_and_gravity_weighs_the_body(quadratic_mesh):
    scene, box = clamped_scene(quadratic_mesh)
    gravity = scene.add(Gravity((0.0, 0.0, -9.81)))
    on_face = np.flatnonzero(np.isclose(quadratic_mesh.vertices[:, 0], 0.0))
    assert np.array_equal(box.vertices, on_face)
    assert (box.vertices >= quadratic_mesh.n_vertices - len(quadratic_mesh.edges())).any()  # mid-edge nodes too
    dofs, g = gravity.gradient(scene.body.positions)
    weight = -g.reshape(-1, 3).sum(axis=0)
    assert weight == pytest.approx([0.0, 0.0, -RHO * LENGTH * WIDTH * WIDTH * 9.81], rel=1e-12, abs=1e-15)
    result = scene.solve_static()
    assert result.converged
    assert np.abs(scene.displacements[box.vertices]).max() == 0.0
    assert scene.displacements[:, 2].min() < -1e-4  # it sags


def test_a_point_load_on_a_node_is_carried_by_the_clamp(quadratic_mesh):
    scene, box = clamped_scene(quadratic_mesh)
    tip = int(np.argmax(quadratic_mesh.vertices[:, 0] + quadratic_mesh.vertices[:, 2]))
    load = scene.add(PointLoad([tip], (0.0, 0.0, -0.05)))
    assert scene.solve_static().converged
    assert scene.displacements[tip, 2] < 0
    # equilibrium: the elastic forces balance the load at the free nodes, the clamp reacts with −f
    internal = scene.body.elastic_gradient().reshape(-1, 3)
    expected = np.zeros_like(internal)
    expected[tip] = load.force[0]
    free = np.setdiff1d(np.arange(quadratic_mesh.n_vertices), box.vertices)
    assert np.abs(internal[free] - expected[free]).max() < 1e-8 * 0.05
    assert internal[box.vertices].sum(axis=0) == pytest.approx([0.0, 0.0, 0.05], abs=1e-9)


def test_a_cable_pulls_a_quadratic_body_and_both_solvers_run(quadratic_mesh):
    scene, _ = clamped_scene(quadratic_mesh)
    points = np.array([[0.038, 0.005, 0.002], [0.02, 0.005, 0.002], [0.002, 0.005, 0.002]])
    cable = scene.add(Cable(points, eyelet_radius=0.004))
    cable.set_shortening(5e-4)
    assert scene.solve_static().converged
    assert cable.shortening == pytest.approx(5e-4, rel=1e-8) and cable.tension > 0
    assert scene.displacements[:, 2].min() < 0  # a cable under the axis bends the beam down
    integrator = ImplicitEuler(scene, dt=1e-3, rayleigh_mass=1.0, rayleigh_stiffness=1e-3, newton_iterations=20)
    cable.set_shortening(1e-3)
    for _ in range(2):
        assert integrator.step().converged
    assert np.all(np.isfinite(scene.body.positions))
