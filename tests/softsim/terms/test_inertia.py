"""InertiaTerm with a consistent mass matrix: its gradient and Hessian are the derivatives of its
energy, the Hessian lies in its pattern, and for lumped masses (a diagonal matrix) it equals the
diagonal form exactly."""
import numpy as np
import pytest
import scipy.sparse as sp

import softsim
from softsim.body import SoftBody
from softsim.material import Material
from softsim.mesh import to_quadratic
from softsim.terms import InertiaTerm


@pytest.fixture(scope="module", params=[1, 2], ids=["linear", "quadratic"])
def body(request):
    mesh = softsim.box_mesh((0, 0, 0), (0.02, 0.01, 0.01), (2, 1, 1))
    return SoftBody(to_quadratic(mesh) if request.param == 2 else mesh, Material(1e5, 0.4, 1070.0))


def stepped(term, body, seed=0):
    rng = np.random.default_rng(seed)
    x_n = body.rest_positions
    term.set_step(x_n, 0.05 * rng.standard_normal(x_n.shape), 1e-3, 2.0)
    return x_n + 1e-4 * rng.standard_normal(x_n.shape)


def test_consistent_mass_derivatives_match_finite_differences(body):
    M = body.mass_matrix()
    term = InertiaTerm(M)
    x = stepped(term, body)
    dofs, g = term.gradient(x)
    h = 1e-7
    g_fd = np.array([(term.energy((x.ravel() + h * e).reshape(x.shape)) - term.energy((x.ravel() - h * e).reshape(x.shape)))
                     / (2 * h) for e in np.eye(x.size)])
    assert np.allclose(g_fd, g, rtol=1e-6, atol=1e-9 * np.abs(g).max())
    p = term.pattern()
    H = sp.coo_matrix((term.hessian(x), (p.rows, p.cols)), shape=(x.size, x.size)).toarray()
    H = H + np.triu(H, 1).T
    c = 1e6 + 2.0 / 1e-3                                   # 1/h² + α/h
    assert np.allclose(H, c * sp.kron(M, np.eye(3)).toarray(), rtol=1e-12, atol=0)
    assert np.all(p.rows <= p.cols)


def test_a_diagonal_matrix_is_the_lumped_term(body):
    lumped, matrix = InertiaTerm(body.masses), InertiaTerm(body.mass_matrix(lumped=True))
    x = stepped(lumped, body, seed=1)
    stepped(matrix, body, seed=1)
    assert np.isclose(lumped.energy(x), matrix.energy(x), rtol=1e-13)
    assert np.allclose(lumped.gradient(x)[1], matrix.gradient(x)[1], rtol=1e-13, atol=0)


def test_consistent_and_lumped_masses_move_a_rigid_translation_alike(body):
    """Both carry the total mass: the kinetic energy of a uniform velocity is ½ m v²."""
    v = np.tile([0.1, -0.2, 0.3], (body.n_vertices, 1))
    total = body.masses.sum()
    for M in (body.mass_matrix(), body.mass_matrix(lumped=True)):
        assert np.isclose(0.5 * np.einsum("ai,ai->", v, M @ v), 0.5 * total * 0.14, rtol=1e-13)
