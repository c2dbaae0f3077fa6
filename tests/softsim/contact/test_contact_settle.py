"""A static contact/friction solve that starts out of contact settles (softsim.contact.settle):
the free block falls along its load onto a 15° plane and sticks where μ > tan 15°, slides (a
clear error) where μ < tan 15°; a start on the plane is named at once."""
import numpy as np
import pytest

from softsim import FixedBox, Material, Scene, SoftBody, box_mesh
from softsim.contact import Contact, Friction, IntersectionError, NoStaticEquilibriumError, Plane

BETA, DHAT, G = np.radians(15.0), 1e-4, 9.81


def incline(mu, gap=3 * DHAT, friction=True):
    body = SoftBody(box_mesh((0, 0, gap), (0.01, 0.01, 0.01 + gap), (2, 2, 2)), Material(1e5, 0.45, 1000.0))
    scene = Scene(body, gravity=(G * np.sin(BETA), 0.0, -G * np.cos(BETA)))
    contact = scene.add(Contact([Plane(name="floor")], activation_distance=DHAT))
    fr = scene.add(Friction(contact, mu=mu)) if friction else None
    return scene, contact, fr


def test_block_above_a_15_degree_plane_sticks_with_mu_0_6():
    scene, contact, friction = incline(0.6)
    bottom = scene.positions[:, 2] < 1e-9 + 3 * DHAT
    result = scene.solve_static("incline: ")
    assert result.converged
    x = scene.positions
    gap = x[bottom, 2]
    assert np.all((gap > 0) & (gap < DHAT))                     # resting within the barrier's reach
    # it fell along its load (the approach): 2.5 d̂ down, 2.5 d̂ tan β along the slope; then the
    # contact vertices slip no more than friction's ε (static friction's creep budget)
    arrived = (3 - 0.5) * DHAT * np.tan(BETA)
    slip = scene.displacements[bottom, 0] - arrived
    assert np.all(np.abs(slip) <= friction.slip_displacement), slip
    # equilibrium: the floor carries the weight, friction the slope's share of it
    weight = scene.body.masses.sum() * G
    np.testing.assert_allclose(contact.total_force(x)[2], weight * np.cos(BETA), rtol=1e-6)
    np.testing.assert_allclose(-friction.friction_forces(x).sum(axis=0)[0], weight * np.sin(BETA), rtol=1e-6)


def test_block_above_a_15_degree_plane_slides_with_mu_0_2():
    scene, _, _ = incline(0.2)
    start = scene.positions.copy()
    with pytest.raises(NoStaticEquilibriumError, match="slides"):
        scene.solve_static("incline: ")
    assert np.array_equal(scene.positions, start)                # put back where it started


def test_block_touching_the_plane_is_named_at_once():
    scene, _, _ = incline(0.6, gap=0.0)
    with pytest.raises(IntersectionError) as info:
        scene.solve_static("incline: ")
    message = str(info.value)
    assert message.startswith("incline: contact:") and "'floor'" in message and "load" not in message


def test_free_body_with_nothing_below_says_so():
    body = SoftBody(box_mesh((0, 0, 0.001), (0.01, 0.01, 0.011), (1, 1, 1)), Material(1e5, 0.45, 1000.0))
    scene = Scene(body, gravity=(0, 0, -9.81))
    scene.add(Contact([Plane(point=(0, 0, 0.02), normal=(0, 0, -1), name="ceiling")], activation_distance=DHAT))
    with pytest.raises(NoStaticEquilibriumError, match="touches nothing in the direction of its load"):
        scene.solve_static()


def test_frictionless_block_falls_onto_the_floor():
    body = SoftBody(box_mesh((0, 0, 0.002), (0.01, 0.01, 0.012), (1, 1, 1)), Material(1e5, 0.45, 1000.0))
    scene = Scene(body, gravity=(0, 0, -9.81))
    contact = scene.add(Contact([Plane(name="floor")], activation_distance=DHAT))
    assert scene.solve_static().converged
    np.testing.assert_allclose(contact.total_force(scene.positions)[2], scene.body.masses.sum() * 9.81, rtol=1e-6)
    assert 0 < scene.positions[:, 2].min() < DHAT


def test_a_held_body_is_not_moved_rigidly():
    body = SoftBody(box_mesh((0, 0, 0.002), (0.01, 0.01, 0.012), (1, 1, 1)), Material(1e5, 0.45, 1000.0))
    scene = Scene(body, gravity=(0, 0, -9.81))
    scene.add(Contact([Plane(name="floor")], activation_distance=DHAT))
    scene.add(FixedBox((-1e-3, -1e-3, 0.011), (0.011, 0.011, 0.013)))
    assert scene.solve_static().converged
    assert scene.positions[:, 2].min() > 0.0019     # hangs from its clamp, far above the floor


def test_block_falls_onto_a_mesh_obstacle_by_ccd():
    from softsim.contact import MeshObstacle
    body = SoftBody(box_mesh((0, 0, 0.003), (0.01, 0.01, 0.013), (1, 1, 1)), Material(1e5, 0.45, 1000.0))
    scene = Scene(body, gravity=(0, 0, -9.81))
    table = MeshObstacle.box((-0.01, -0.01, -0.005), (0.02, 0.02, 0.0), name="table")
    contact = scene.add(Contact([table], activation_distance=DHAT))
    scene.add(Friction(contact, mu=0.5))
    assert scene.solve_static().converged
    np.testing.assert_allclose(contact.total_force(scene.positions)[2], scene.body.masses.sum() * 9.81, rtol=1e-6)
    assert 0 < scene.positions[:, 2].min() < DHAT
    # straight down, no slide (the mean moves by the tets' asymmetric Poisson expansion, ~3e-7 m)
    np.testing.assert_allclose(scene.displacements[:, :2].mean(axis=0), 0.0, atol=1e-6)
