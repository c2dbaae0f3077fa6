"""Two soft bodies in one scene (each its own mesh, material and element order) pressed together:
intersection-free (brute force), Newton's third law and the force balance across the contact."""
import numpy as np
import pytest

from softsim import Material, Scene, SoftBody, box_mesh
from softsim.constraints import FixedBox
from softsim.contact import Contact, Friction, Plane
from softsim.forces import PointLoad
from softsim.mesh import to_quadratic
from softsim.multibody import BodySet, interpenetrations, points_in_tets

DHAT = 2e-4   # m


def interpenetrating(scene) -> int:
    """Vertices of any body strictly inside an element of another body (brute force)."""
    return sum(interpenetrations(scene.body).values())


def two_blocks(load=0.2, friction=False, lateral=0.0):
    """A quadratic 20 mm block (E = 200 kPa) clamped at its base, a linear 10 mm block (E = 50 kPa)
    0.1 mm above it, pressed down by ``load`` N (and sideways by ``lateral`` N) on its top."""
    lower = SoftBody(to_quadratic(box_mesh((0, 0, 0), (0.02, 0.02, 0.01), (2, 2, 1))), Material(2e5, 0.4, 1000.0))
    upper = SoftBody(box_mesh((0.005, 0.005, 0.0101), (0.015, 0.015, 0.0201), (2, 2, 2)), Material(5e4, 0.45, 1000.0))
    scene = Scene(BodySet([lower, upper], names=["lower", "upper"]))
    scene.add(FixedBox((-1, -1, -1e-9), (1, 1, 1e-9)), body=lower)
    top = upper.mesh.select_box((-1, -1, 0.0201 - 1e-9), (1, 1, 1))
    scene.add(PointLoad(top, [lateral / len(top), 0.0, -load / len(top)]), body=upper)
    contact = scene.add(Contact([Plane((0, 0, -1e-3))], activation_distance=DHAT))
    fr = scene.add(Friction(contact, mu=0.5, slip_displacement=1e-5)) if friction else None
    return scene, lower, upper, contact, fr


def test_two_bodies_pressed_together_balance_forces_across_the_contact():
    load = 0.2
    scene, lower, upper, contact, _ = two_blocks(load)
    assert scene.body.n_vertices == lower.n_vertices + upper.n_vertices
    result = scene.solve_static()
    assert result.converged
    x = scene.body.positions
    f = contact.contact_forces(x)
    on_upper = f[scene.body.vertex_slice(1)].sum(axis=0)
    on_lower = f[scene.body.vertex_slice(0)].sum(axis=0)
    # the upper block is held by the contact alone: it balances the load to solver tolerance
    assert abs(on_upper[2] - load) <= 1e-3 * load
    np.testing.assert_allclose(on_upper[:2], 0.0, atol=1e-3 * load)
    # Newton's third law across the contact (the floor is out of reach)
    np.testing.assert_allclose(on_lower, -on_upper, atol=1e-9 * load)
    assert contact.minimum_distance(x) > 0
    assert interpenetrating(scene) == 0
    # the upper block came down onto the lower one (it moved about its 0.1 mm gap)
    assert upper.displacements[:, 2].mean() < -5e-5


def test_bodies_without_self_contact_may_overlap_nothing_but_each_other():
    scene, lower, upper, contact, _ = two_blocks()
    # the pairs of the IPC mesh are between the bodies only: no pair inside one body
    contact.stiffness  # attached
    assert contact.between_bodies and not contact.self_contact
    assert set(np.unique(contact.surface_body)) == {0, 1}


def test_friction_between_bodies_holds_a_lateral_load_below_mu_n():
    load, lateral = 0.2, 0.05          # μ N = 0.1 N > 0.05 N: the upper block sticks
    scene, lower, upper, contact, friction = two_blocks(load, friction=True, lateral=lateral)
    scene.solve_static()
    friction.hold_reference(scene.body.positions)
    for _ in range(4):                 # lagged iterations: λ and the tangents at the last solution
        result = scene.solve_static()
        assert result.converged
    x = scene.body.positions
    s = scene.body.vertex_slice(1)
    f_contact = contact.contact_forces(x)[s].sum(axis=0)
    dofs, g = friction.gradient(x)
    f_friction = np.zeros(scene.body.n_dofs)
    np.add.at(f_friction, dofs, -g)
    f_friction = f_friction.reshape(-1, 3)[s].sum(axis=0)
    # contact and friction together hold the upper block against the applied load
    np.testing.assert_allclose(f_contact + f_friction, [-lateral, 0.0, load], atol=1e-3 * load)
    # friction carries the lateral load (the rest: contact normals tilted as the blocks shear), below μ N
    assert abs(f_friction[0] + lateral) <= 0.05 * lateral
    assert np.linalg.norm(f_friction[:2]) < friction.mu * f_contact[2]
    assert interpenetrating(scene) == 0


def test_body_argument_is_checked():
    scene, lower, upper, contact, _ = two_blocks()
    stranger = SoftBody(box_mesh((0, 0, 0), (0.01, 0.01, 0.01), (1, 1, 1)), Material(1e5, 0.4))
    with pytest.raises(ValueError, match="not a body of this set"):
        scene.add(FixedBox((-1, -1, -1), (1, 1, 1)), body=stranger)
    single = Scene(stranger)
    single.add(FixedBox((-1, -1, -1), (1, 1, 1)), body=stranger)     # its own body: fine
    with pytest.raises(ValueError, match="one body"):
        single.add(FixedBox((-1, -1, -1), (1, 1, 1)), body=upper)


def test_the_brute_force_check_sees_an_overlap():
    """The check itself: a block moved into the other is reported, the separated pair is not."""
    scene, lower, upper, contact, _ = two_blocks()
    assert interpenetrating(scene) == 0
    x = scene.body.positions
    x[scene.body.vertex_slice(1), 2] -= 0.003           # 2.9 mm into the lower block
    assert interpenetrations(scene.body, x).get((1, 0), 0) > 0
    inside = points_in_tets(np.array([[0.01, 0.01, 0.005], [0.01, 0.01, 0.02]]), lower.rest_positions,
                            lower.mesh.corner_tets)
    assert inside.tolist() == [True, False]


def test_a_multibody_run_restored_from_its_checkpoint_repeats_bit_for_bit():
    from softsim.solver import ImplicitEuler
    scene, lower, upper, contact, friction = two_blocks(friction=True, lateral=0.02)
    integrator = ImplicitEuler(scene, 2e-3, rayleigh_mass=2.0, newton_iterations=6, tolerance=1e-8)
    for _ in range(2):
        integrator.step()
    saved = integrator.checkpoint()
    for _ in range(2):
        integrator.step()
    first = scene.state()
    integrator.restore(saved)
    for _ in range(2):
        integrator.step()
    assert scene.state() == first
    assert np.abs(upper.displacements).max() > 1e-5         # it moved


def test_a_list_of_bodies_makes_a_named_body_set():
    a = SoftBody(box_mesh((0, 0, 0), (0.01, 0.01, 0.01), (1, 1, 1)), Material(1e5, 0.4))
    b = SoftBody(box_mesh((0, 0, 0.02), (0.01, 0.01, 0.03), (1, 1, 1)), Material(1e5, 0.4))
    scene = Scene([a, b], names=["a", "b"])
    assert isinstance(scene.body, BodySet) and scene.body.names == ["a", "b"] and scene.bodies == [a, b]
    assert Scene([a, b]).body.names == ["body", "body-2"]
    with pytest.raises(TypeError, match="list of bodies"):
        Scene(a, names=["a"])
