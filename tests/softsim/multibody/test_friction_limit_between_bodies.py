"""A block squeezed between two soft pads and pulled down through them: friction between bodies
at the friction limit, F = μ N to 2 % (N the normal force the pads press with), and below the
limit it holds."""
import numpy as np

from softsim import Material, Scene, SoftBody, box_mesh
from softsim.constraints import PrescribedMotion, RigidPath
from softsim.contact import Contact, Friction
from softsim.multibody import BodySet, interpenetrations

MU, DHAT, EPS = 0.4, 1e-4, 1e-6     # -, m, m
GAP, SQUEEZE, SLIDE = 1.5e-4, 3.5e-4, 1e-3   # m


def squeezed_block():
    """Pads x ∈ [−10, −0.15] mm and [10.15, 20] mm (their outer faces moved in by 0.35 mm from
    t = 0 to 1), the block x ∈ [0, 10] mm between them, held by its top face, which moves down
    by 1 mm from t = 1 to 2."""
    left = SoftBody(box_mesh((-0.01, 0, 0), (-GAP, 0.01, 0.01), (2, 2, 2)), Material(1e5, 0.4))
    right = SoftBody(box_mesh((0.01 + GAP, 0, 0), (0.02, 0.01, 0.01), (2, 2, 2)), Material(1e5, 0.4))
    block = SoftBody(box_mesh((0, 0.002, -0.004), (0.01, 0.008, 0.014), (2, 2, 4)), Material(2e5, 0.4))
    scene = Scene(BodySet([left, right, block], names=["left", "right", "block"]))
    moves = [scene.add(PrescribedMotion(RigidPath([0, 1], [[0, 0, 0], [SQUEEZE, 0, 0]]),
                                        box=((-1, -1, -1), (-0.01 + 1e-9, 1, 1))), body=left),
             scene.add(PrescribedMotion(RigidPath([0, 1], [[0, 0, 0], [-SQUEEZE, 0, 0]]),
                                        box=((0.02 - 1e-9, -1, -1), (1, 1, 1))), body=right),
             scene.add(PrescribedMotion(RigidPath([1, 2], [[0, 0, 0], [0, 0, -SLIDE]]),
                                        box=((-1, -1, 0.014 - 1e-9), (1, 1, 1))), body=block)]
    contact = scene.add(Contact(activation_distance=DHAT))
    friction = scene.add(Friction(contact, mu=MU, slip_displacement=EPS))
    return scene, block, moves, contact, friction


def forces_on(scene, k, contact, friction):
    """(normal N, vertical friction F) on body k: Σ |contact force x| and Σ friction z, N."""
    x = scene.body.positions
    s = scene.body.vertex_slice(k)
    normal = np.abs(contact.contact_forces(x)[s, 0]).sum()
    dofs, g = friction.gradient(x)
    f = np.zeros(scene.body.n_dofs)
    np.add.at(f, dofs, -g)
    return normal, f.reshape(-1, 3)[s, 2].sum()


def solve_with_lagged_friction(scene, friction, iterations=6):
    """A static solve, then IPC's lagged iterations (normal forces and tangents at the last solution,
    the slip measured from the same start) until they settle."""
    start = scene.body.positions
    friction.hold_reference(start)
    assert scene.solve_static().converged
    for _ in range(iterations):
        assert scene.solve_static().converged
        if friction.lag_change(scene.body.positions) < 1e-6:
            break
    friction.release_reference()


def test_a_block_pulled_through_squeezing_pads_slides_at_mu_n():
    scene, block, moves, contact, friction = squeezed_block()
    for m in moves:
        m.move_to(1.0)
    solve_with_lagged_friction(scene, friction)
    normal, _ = forces_on(scene, 2, contact, friction)
    assert normal > 0.05                               # the pads press on the block (N)
    for m in moves:
        m.move_to(2.0)
    solve_with_lagged_friction(scene, friction)
    normal, friction_up = forces_on(scene, 2, contact, friction)
    assert friction_up > 0                             # friction opposes the downward slide
    assert abs(friction_up - MU * normal) <= 0.02 * MU * normal
    assert not interpenetrations(scene.body)
    bottom = block.mesh.select_box((-1, -1, -1), (1, 1, -0.004 + 1e-9))
    assert block.displacements[bottom, 2].mean() < -0.5 * SLIDE      # it slid, not just sheared


def test_below_the_limit_the_pads_hold_the_block():
    """A pull of a tenth of the slide: the contacts stick (slip below 5 ε) and friction < μ N."""
    scene, block, moves, contact, friction = squeezed_block()
    for m in moves:
        m.move_to(1.0)
    solve_with_lagged_friction(scene, friction)
    moves[2].move_to(1.0 + 1e-3)                       # 1 µm down
    solve_with_lagged_friction(scene, friction)
    normal, friction_up = forces_on(scene, 2, contact, friction)
    assert 0 < friction_up < MU * normal
