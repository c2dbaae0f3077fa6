"""Prescribed motion of a region along a rigid path, and kinematic (moving) obstacles."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from softsim import Material, Scene, SoftBody, box_mesh
from softsim.constraints import PrescribedMotion, RigidPath
from softsim.contact import Contact, IntersectionError, MeshObstacle, Plane
from softsim.solver import ImplicitEuler


def test_a_rigid_path_interpolates_translation_linearly_and_rotation_on_the_shortest_arc():
    path = RigidPath([0.0, 2.0], translations=[[0, 0, 0], [0.02, 0, -0.01]], rotations=[[0, 0, 0], [0, 0, 0.8]])
    np.testing.assert_allclose(path.translation(0.5), [0.005, 0, -0.0025], atol=1e-15)
    half = Rotation.from_matrix(path.rotation(1.0)).as_rotvec()
    np.testing.assert_allclose(half, [0, 0, 0.4], atol=1e-12)
    np.testing.assert_allclose(path.translation(5.0), [0.02, 0, -0.01])       # held after the last key
    np.testing.assert_allclose(path.rotation(-1.0), np.eye(3), atol=1e-15)    # and before the first


@pytest.mark.parametrize("bad, message", [
    (dict(times=[0.0, 0.0]), "increasing"),
    (dict(times=[0.0, 1.0], translations=[[0, 0, 0]]), r"\(2, 3\)"),
])
def test_a_bad_path_is_refused(bad, message):
    with pytest.raises(ValueError, match=message):
        RigidPath(**bad)


def test_a_free_body_driven_by_one_face_moves_rigidly():
    """No load but the moved face: the equilibrium is the rigid motion of the whole body (zero strain)."""
    body = SoftBody(box_mesh((0, 0, 0), (0.03, 0.01, 0.01), (3, 1, 1)), Material(1e5, 0.4))
    scene = Scene(body)
    angle = np.array([0.0, 0.0, 0.5])
    path = RigidPath([0.0, 1.0], translations=[[0, 0, 0], [0.004, -0.002, 0.003]], rotations=[[0, 0, 0], angle])
    face = scene.add(PrescribedMotion(path, box=((-1e-9, -1, -1), (1e-9, 1, 1)), pivot=(0, 0.005, 0.005)))
    face.move_to(1.0)
    assert scene.solve_static().converged
    R = Rotation.from_rotvec(angle).as_matrix()
    p = np.array([0, 0.005, 0.005])
    expected = p + [0.004, -0.002, 0.003] + (body.rest_positions - p) @ R.T
    np.testing.assert_allclose(body.positions[face.vertices], expected[face.vertices], atol=1e-15)
    np.testing.assert_allclose(body.positions, expected, atol=1e-9)
    assert body.elastic_energy() < 1e-12


def test_the_region_follows_its_path_step_by_step_in_dynamics():
    body = SoftBody(box_mesh((0, 0, 0), (0.03, 0.01, 0.01), (3, 1, 1)), Material(1e5, 0.4, 1000.0))
    scene = Scene(body)
    lift = scene.add(PrescribedMotion(RigidPath([0.0, 0.1], [[0, 0, 0], [0, 0, 0.01]]), box=((-1e-9, -1, -1), (1e-9, 1, 1))))
    integrator = ImplicitEuler(scene, 0.01, rayleigh_mass=1.0)
    for k in range(1, 6):
        lift.move_to(k * 0.01)
        integrator.step()
        np.testing.assert_allclose(body.displacements[lift.vertices, 2], 0.001 * k, atol=1e-15)
    assert body.displacements[:, 2].max() > body.displacements[:, 2].min() >= 0.0 - 1e-6


def _block_on_floor():
    body = SoftBody(box_mesh((0, 0, 1e-4), (0.01, 0.01, 0.0101), (2, 2, 2)), Material(1e5, 0.45, 1000.0))
    scene = Scene(body, gravity=(0, 0, -9.81))
    pusher = MeshObstacle.box((-0.0052, 0.002, 0.001), (-0.0002, 0.008, 0.006), name="pusher")
    contact = scene.add(Contact([Plane(name="floor"), pusher], activation_distance=1e-4))
    return scene, body, contact


def test_a_kinematic_pusher_pushes_the_block_and_never_enters_it():
    """A pusher moved by 0.02 mm per step (less than the gap the barrier keeps: each move is checked
    by CCD before the step) pushes a block along a frictionless floor."""
    scene, body, contact = _block_on_floor()
    dt, speed, steps = 0.001, 0.02, 20      # s, m/s: 0.4 mm in all, the first 0.2 mm to reach the block
    integrator = ImplicitEuler(scene, dt, rayleigh_mass=5.0, newton_iterations=8, tolerance=1e-6)
    for k in range(1, steps + 1):
        contact.move_obstacle("pusher", translation=(speed * dt * k, 0.0, 0.0))
        integrator.step()
        assert contact.minimum_distance(body.positions) > 0
        pusher = contact.meshes[0].vertices
        assert body.positions[:, 0].min() > pusher[:, 0].max()      # the block stays ahead of the pusher face
    assert body.displacements[:, 0].mean() > 0.1e-3                  # pushed along (0.2 mm of contact travel)


def test_a_move_through_the_body_is_refused():
    scene, body, contact = _block_on_floor()
    with pytest.raises(IntersectionError, match="smaller steps"):
        contact.move_obstacle("pusher", translation=(0.02, 0.0, 0.0))
    with pytest.raises(ValueError, match="no mesh obstacle 'floor'"):
        contact.move_obstacle("floor", translation=(0.0, 0.0, 0.001))
