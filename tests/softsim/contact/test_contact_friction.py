"""Smoothed lagged Coulomb friction (softsim.contact.Friction): the threshold on a tilted plane
(sticks for tan β < μ, slides for tan β > μ with acceleration g (sin β − μ cos β)), μ per pair of
regions, switchable μ, clear errors."""
import numpy as np
import pytest

from softsim import Material, Scene, SoftBody, box_mesh
from softsim.contact import Contact, Friction, Plane
from softsim.mesh import TetMesh
from softsim.solver import ImplicitEuler

G, MU, DT, STEPS = 9.81, 0.5, 2e-3, 60


def _block_on_tilted_floor(tan_beta, mu=MU):
    """A 10 mm block settled on the floor under the normal part of gravity; then gravity tilts by
    β (the same as tilting the floor). Implicit Euler, no damping, ε_v = 1e-4 m/s."""
    beta = np.arctan(tan_beta)
    body = SoftBody(box_mesh((0, 0, 2e-5), (0.01, 0.01, 0.01002), (2, 2, 2)), Material(1e5, 0.45, 1000.0))
    scene = Scene(body, gravity=(0.0, 0.0, -G * np.cos(beta)))
    contact = scene.add(Contact([Plane(name="floor")], activation_distance=1e-4))
    scene.add(Friction(contact, mu=mu, slip_displacement=1e-4 * DT))
    assert scene.solve_static().converged
    scene.gravity.set((G * np.sin(beta), 0.0, -G * np.cos(beta)))
    integrator = ImplicitEuler(scene, DT, newton_iterations=30, tolerance=1e-9)
    x0 = body.positions[:, 0].mean()
    velocity = []
    for _ in range(STEPS):
        integrator.step()
        velocity.append(integrator.velocities[:, 0].mean())
    return beta, body.positions[:, 0].mean() - x0, np.array(velocity)


def test_a_block_sticks_below_the_friction_angle():
    beta, travelled, _ = _block_on_tilted_floor(0.6 * MU)
    frictionless = 0.5 * G * np.sin(beta) * (STEPS * DT) ** 2
    assert abs(travelled) < 1e-3 * frictionless, f"crept {travelled * 1e6:.1f} µm of {frictionless * 1e3:.1f} mm"


def test_a_block_slides_above_the_friction_angle_with_the_coulomb_acceleration():
    beta, travelled, velocity = _block_on_tilted_floor(1.4 * MU)
    t = DT * np.arange(1, STEPS + 1)
    late = slice(STEPS // 2, None)                   # past the smoothed start (slip < ε)
    acceleration = np.polyfit(t[late], velocity[late], 1)[0]
    expected = G * (np.sin(beta) - MU * np.cos(beta))
    assert acceleration == pytest.approx(expected, rel=0.02)
    assert travelled > 0


def _two_region_bar():
    """Two 10 mm blocks glued into one body: region 0 ("foot") and region 1 ("body")."""
    a = box_mesh((0, 0, 5e-5), (0.01, 0.01, 0.01005), (1, 1, 1))
    b = box_mesh((0.01, 0, 5e-5), (0.02, 0.01, 0.01005), (1, 1, 1))
    vertices = np.vstack([a.vertices, b.vertices])
    _, first, inverse = np.unique(np.round(vertices, 12), axis=0, return_index=True, return_inverse=True)
    tets = inverse.ravel()[np.vstack([a.tets, b.tets + a.n_vertices])]
    mesh = TetMesh.from_arrays(vertices[first], tets, np.r_[np.zeros(a.n_tets, int), np.ones(b.n_tets, int)],
                               region_names={0: "foot", 1: "body"})
    return SoftBody(mesh, Material(1e5, 0.45, 1000.0))


def test_mu_per_pair_of_region_and_obstacle_and_switching_it():
    body = _two_region_bar()
    scene = Scene(body)
    contact = scene.add(Contact([Plane(name="floor"), Plane((0, 0, 0.05), (0, 0, -1), name="ceiling")]))
    friction = scene.add(Friction(contact, mu=0.2, pairs={("foot", "floor"): 1.5, (1, "ceiling"): 0.05}))
    assert friction.mu_of("foot", "floor") == friction.mu_of(0, "floor") == 1.5
    assert friction.mu_of(1, "floor") == 0.2 and friction.mu_of(1, "ceiling") == 0.05
    mu = friction.vertex_mu("floor")
    xs = body.rest_positions[contact.surface.vertices]
    assert np.all(mu[xs[:, 0] < 0.01 - 1e-9] == 1.5) and np.all(mu[xs[:, 0] > 0.01 + 1e-9] == 0.2)
    assert np.all(mu[np.abs(xs[:, 0] - 0.01) < 1e-9] == 1.5)          # shared vertices: the larger μ
    friction.set_mu("foot", "floor", 0.1)                               # a leg lifted: low friction
    assert friction.vertex_mu("floor").max() == pytest.approx(0.2)


@pytest.mark.parametrize("kwargs, message", [
    ({"mu": -0.1}, "mu must be a finite number >= 0"),
    ({"pairs": {("toe", "floor"): 0.3}}, "no region 'toe'"),
    ({"pairs": {(0, "wall"): 0.3}}, "no obstacle 'wall'"),
    ({"slip_displacement": 0.0}, "slip_displacement must be a positive"),
])
def test_bad_friction_settings_are_refused(kwargs, message):
    scene = Scene(_two_region_bar())
    contact = scene.add(Contact([Plane(name="floor")]))
    with pytest.raises(ValueError, match=message):
        scene.add(Friction(contact, **kwargs))


def test_friction_needs_a_contact_term():
    with pytest.raises(TypeError, match="needs the softsim.contact.Contact term"):
        Friction(Plane())


def _block_with_friction(mu=0.8, **kwargs):
    """A 10 mm block resting on the floor (settled) with friction lagged there."""
    body = SoftBody(box_mesh((0, 0, 5e-5), (0.01, 0.01, 0.01005), (2, 2, 2)), Material(1e5, 0.45, 1000.0))
    scene = Scene(body, gravity=(0.0, 0.0, -G))
    contact = scene.add(Contact([Plane(name="floor")], activation_distance=1e-4))
    friction = scene.add(Friction(contact, mu=mu, slip_displacement=1e-5, **kwargs))
    assert scene.solve_static().converged
    return scene, body, friction


def test_a_newton_step_along_a_free_slide_starts_no_further_than_the_trust_region():
    """A sideways step 10⁴ × the block's size (what Newton predicts along the rigid slide when
    every contact slides) is cut to ``max_slip_step``; a small step is taken whole."""
    scene, body, friction = _block_with_friction(max_slip_step=2e-3)
    x = body.positions
    assert friction.max_step(x, np.tile([1e-5, 0.0, 0.0], (len(x), 1))) == 1.0
    alpha = friction.max_step(x, np.tile([100.0, 0.0, 0.0], (len(x), 1)))
    assert alpha == pytest.approx(2e-3 / 100.0)


def test_a_step_that_turns_a_sliding_contact_back_stops_at_coulombs_kink():
    """Lagged where the block had slid 1 mm in +x, a step of −3 mm starts at α = 1/3: where the
    slip passes through zero (the Newton model, linear in a sliding contact's slip, misses the
    kink of |u| there)."""
    scene, body, friction = _block_with_friction()
    x = body.positions
    friction.lag(x, reference=x - [1e-3, 0.0, 0.0])
    assert friction.max_step(x, np.tile([-3e-3, 0.0, 0.0], (len(x), 1))) == pytest.approx(1 / 3)
    assert friction.max_step(x, np.tile([3e-3, 0.0, 0.0], (len(x), 1))) == 1.0   # sliding on: no kink


def test_a_held_reference_measures_the_slip_over_several_solves():
    """hold_reference keeps the slip's origin for every solve until release_reference: the
    lag's reference is the held positions, not the solve's start."""
    scene, body, friction = _block_with_friction()
    start = body.positions
    friction.hold_reference(start - [2e-4, 0.0, 0.0])
    body.positions = start + [1e-4, 0.0, 0.0]
    friction.begin_solve(body.positions)
    assert np.allclose(friction._lag[0], start - [2e-4, 0.0, 0.0])
    assert friction.lag_change(body.positions) == pytest.approx(0.0, abs=1e-12)
    friction.release_reference()
    friction.begin_solve(body.positions)
    assert np.allclose(friction._lag[0], body.positions)


def test_a_bad_trust_region_is_refused():
    contact = Contact([Plane(name="floor")])
    with pytest.raises(ValueError, match="max_slip_step must be a positive length"):
        Friction(contact, max_slip_step=-1.0)
