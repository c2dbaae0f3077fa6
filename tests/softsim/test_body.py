"""SoftBody: the assembled gradient and Hessian are the derivatives of the assembled energy, and a
rigid motion stores no energy and produces no force."""
import numpy as np
import pytest

import softsim
from softsim.body import SoftBody
from softsim.material import Material
from softsim.solver.assembly import StiffnessAssembler


def random_body(model, seed=0):
    rng = np.random.default_rng(seed)
    mesh = softsim.box_mesh((0, 0, 0), (0.02, 0.015, 0.01), (2, 2, 1))
    mesh = softsim.TetMesh.from_arrays(mesh.vertices + 5e-4 * rng.uniform(-1, 1, mesh.vertices.shape), mesh.tets,
                                       mesh.regions, fix_orientation=True)
    body = SoftBody(mesh, Material(2e5, 0.42, model=model))
    body.positions = mesh.vertices + 1e-3 * rng.standard_normal(mesh.vertices.shape)  # a random deformation
    assert body.element_determinants().min() > 0
    return body


@pytest.mark.parametrize("model", ["stable_neo_hookean", "corotational"])
def test_gradient_matches_finite_differences_of_energy(model):
    body = random_body(model)
    x0 = body.positions.ravel()
    g = body.elastic_gradient().ravel()
    h = 1e-7
    g_fd = np.zeros_like(g)
    for d in range(len(x0)):
        for sign in (1, -1):
            x = x0.copy()
            x[d] += sign * h
            body.positions = x
            g_fd[d] += sign * body.elastic_energy() / (2 * h)
    assert np.linalg.norm(g_fd - g) / np.linalg.norm(g) < 1e-6


@pytest.mark.parametrize("model", ["stable_neo_hookean", "corotational"])
def test_assembled_hessian_matches_finite_differences_of_gradient(model):
    body = random_body(model, seed=1)
    assembler = StiffnessAssembler(body)
    x0 = body.positions.ravel()
    body.compute_element_hessians()
    K = assembler.full_matrix(assembler.element_data()).toarray()
    h = 1e-7
    K_fd = np.zeros_like(K)
    for d in range(len(x0)):
        x = x0.copy()
        x[d] += h
        body.positions = x
        gp = body.elastic_gradient().ravel()
        x[d] -= 2 * h
        body.positions = x
        K_fd[:, d] = (gp - body.elastic_gradient().ravel()) / (2 * h)
    assert np.linalg.norm(K_fd - K) / np.linalg.norm(K) < 1e-6
    assert np.allclose(K, K.T)


@pytest.mark.parametrize("model", ["stable_neo_hookean", "corotational"])
def test_rigid_motion_is_free_of_energy_and_force(model):
    body = random_body(model, seed=2)
    X = body.rest_positions
    angle = 0.9
    c, s = np.cos(angle), np.sin(angle)
    Q = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, c, s], [0, -s, c]])
    body.positions = X @ Q.T + np.array([0.3, -0.1, 2.0])
    scale = body.materials[0].youngs_modulus * 0.02 ** 2  # N, a force scale of this body
    assert abs(body.elastic_energy()) < 1e-12 * scale * 0.02
    assert np.abs(body.elastic_gradient()).max() < 1e-10 * scale
    body.positions = X * 1.01                            # not rigid: energy and forces appear
    assert body.elastic_energy() > 1e-8 * scale * 0.02


@pytest.mark.parametrize("model", ["stable_neo_hookean", "corotational"])
def test_corotated_rest_stiffness_is_the_rotated_rest_stiffness_and_psd(model):
    """Q K⁰ Qᵀ (Q = diag(R, R, R, R), R the polar rotation of F): the damping stiffness of the
    integrator. Under a rigid rotation it is the exact Hessian; under any deformation it is PSD
    (the exact Hessian of a compressed element is not)."""
    from scipy.spatial.transform import Rotation
    body = random_body(model)
    R = Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix()
    body.positions = body.rest_positions @ R.T + [0.01, 0.02, -0.03]
    assert np.allclose(body.corotated_rest_hessians(), body.element_hessians(), rtol=0,
                       atol=1e-9 * np.abs(body.rest_element_hessians()).max())
    rng = np.random.default_rng(3)
    x = body.rest_positions * [0.6, 1.0, 1.0] + 2e-3 * rng.standard_normal(body.rest_positions.shape)
    body.positions = x
    K = body.corotated_rest_hessians()
    U, _, Vt = np.linalg.svd(body.deformation_gradients())
    Re = U @ Vt
    Q = np.zeros((body.n_tets, 12, 12))
    for a in range(4):
        Q[:, 3 * a:3 * a + 3, 3 * a:3 * a + 3] = Re
    K0 = body.rest_element_hessians()
    assert np.allclose(K, Q @ K0 @ Q.transpose(0, 2, 1), rtol=0, atol=1e-9 * np.abs(K0).max())
    w = np.linalg.eigvalsh(K)
    assert w.min() >= -1e-10 * w.max()
    assert np.linalg.eigvalsh(body.element_hessians()).min() < -1e-6 * w.max()   # the tangent is not PSD
