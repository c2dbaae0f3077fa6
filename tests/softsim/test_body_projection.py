"""SPD projection of element Hessians (the fallback of Newton when the Hessian is indefinite)."""
import numpy as np
import pytest

from softsim.body import SoftBody
from softsim.material import Material
from softsim.mesh import box_mesh


def brute_force_projection(H):
    w, V = np.linalg.eigh(H)
    return np.einsum("eij,ej,ekj->eik", V, np.maximum(w, 0.0), V)


@pytest.mark.parametrize("model", ["stable_neo_hookean", "corotational"])
def test_projection_equals_a_dense_eigen_projection_of_every_element(model):
    mesh = box_mesh(divisions=(3, 2, 2))
    body = SoftBody(mesh, Material(1e5, 0.45, model=model))
    rng = np.random.default_rng(3)
    # compress, stretch and shear so that many elements are indefinite
    A = np.array([[0.7, 0.2, 0.0], [0.0, 1.3, 0.1], [0.1, 0.0, 0.8]])
    body.positions = mesh.vertices @ A.T + 0.03 * rng.standard_normal(mesh.vertices.shape)
    H = body.element_hessians()
    lowest = np.linalg.eigvalsh(H)[:, 0]
    indefinite = lowest < -1e-9 * np.abs(H).max()
    assert indefinite.any() and not indefinite.all()
    P = body.projected_element_hessians()
    assert np.allclose(P, brute_force_projection(H), atol=1e-9 * np.abs(H).max())
    assert np.linalg.eigvalsh(P)[:, 0].min() > -1e-9 * np.abs(H).max()
    if model == "stable_neo_hookean":
        # the analytic eigenvalue test picks exactly the indefinite elements (up to round-off at
        # zero eigenvalues): never fewer, or an indefinite element would not be projected
        near_zero_or_below = lowest < 1e-9 * np.abs(H).max()
        assert indefinite.sum() <= body.last_projection_count <= near_zero_or_below.sum()
