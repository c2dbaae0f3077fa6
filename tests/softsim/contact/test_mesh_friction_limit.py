"""Sliding friction against a mesh obstacle is μ N, as against a plane (regression: the IPC pairs
applied μ = 1 whatever μ was asked for, ipctk ≥ 1.6 using its *effective lagged* μ)."""
import numpy as np
import pytest

from softsim import Material, Scene, SoftBody, box_mesh
from softsim.constraints import PrescribedMotion, RigidPath
from softsim.contact import Contact, Friction, MeshObstacle, Plane

MU = 0.4


@pytest.mark.parametrize("kind", ["plane", "mesh"])
def test_a_block_dragged_over_an_obstacle_feels_mu_times_its_normal_force(kind):
    body = SoftBody(box_mesh((0, 0, 5e-5), (0.01, 0.01, 0.01005), (2, 2, 2)), Material(1e5, 0.4))
    scene = Scene(body)
    floor = Plane(name="floor") if kind == "plane" else MeshObstacle.box((-0.02, -0.02, -0.01), (0.03, 0.03, 0.0),
                                                                        name="floor")
    # the top face pressed down 0.1 mm, then dragged 1 mm along x (≫ ε: every contact slides)
    top = scene.add(PrescribedMotion(RigidPath([0, 1, 2], [[0, 0, 0], [0, 0, -1e-4], [1e-3, 0, -1e-4]]),
                                     box=((-1, -1, 0.01005 - 1e-9), (1, 1, 1))))
    contact = scene.add(Contact([floor], activation_distance=1e-4))
    friction = scene.add(Friction(contact, mu=MU, slip_displacement=1e-6))
    for t in (1.0, 2.0):
        top.move_to(t)
        friction.hold_reference(body.positions)
        for _ in range(8):               # lagged iterations: λ and the tangents at the last solution
            assert scene.solve_static().converged
        friction.release_reference()
    x = body.positions
    normal = contact.total_force(x)[2]
    dofs, g = friction.gradient(x)
    f = np.zeros(body.n_dofs)
    np.add.at(f, dofs, -g)
    drag = -f.reshape(-1, 3).sum(axis=0)[0]
    assert normal > 0.1
    assert drag == pytest.approx(MU * normal, rel=2e-3)
