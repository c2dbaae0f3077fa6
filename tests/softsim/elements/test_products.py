"""Matrix-free Hessian products of linear tets (softsim.elements.products): every product equals
the assembled element matrices times the vector, for each material model, at any state, and the
per-element stiffnesses of several terms add up to the sum of their matrices."""
import numpy as np
import pytest

import softsim
from softsim.body import SoftBody
from softsim.elements.products import PACKED, SLOT
from softsim.material import Material
from softsim.terms.operator import ElementStiffnessOperator


def _body(model):
    mesh = softsim.box_mesh((0, 0, 0), (0.06, 0.01, 0.01), (6, 2, 2))
    body = SoftBody(mesh, Material(1e6, 0.3, 1000.0, model=model))
    body.displacements = 2e-3 * np.random.default_rng(0).standard_normal((body.n_vertices, 3))
    return body


def _apply(body, blocks, v):
    """Σ_e K_e v_e from explicit (m, 12, 12) element matrices."""
    dofs = (3 * body.mesh.tets[:, :, None] + np.arange(3)).reshape(body.n_tets, 12)
    out = np.zeros(body.n_dofs)
    np.add.at(out, dofs, np.einsum("eij,ej->ei", blocks, v[dofs]))
    return out


def test_the_packed_layout_is_the_upper_triangle_row_by_row():
    slots = [SLOT[r][c] for r in range(9) for c in range(r, 9)]
    assert slots == list(range(PACKED)) and all(SLOT[r][c] == SLOT[c][r] for r in range(9) for c in range(9))


def _hessian_product(body, v):
    """(∂²E/∂x²) v at the body's positions, matrix-free: the element's stiffnesses applied to v."""
    return body.element.stress_product(v, body.element.stiffness())


@pytest.mark.parametrize("model", ["stable_neo_hookean",
                                   pytest.param("corotational", marks=pytest.mark.slow)])   # 35 s of compiling
def test_the_hessian_product_equals_the_element_hessians_times_the_vector(model):
    body = _body(model)
    v = np.random.default_rng(1).standard_normal(body.n_dofs)
    expected = _apply(body, body.element_hessians(), v)
    assert np.abs(_hessian_product(body, v) - expected).max() <= 1e-12 * np.abs(expected).max()
    # a new state: the stiffnesses are recomputed (they are cached per state, not forever)
    body.displacements = -body.displacements
    expected = _apply(body, body.element_hessians(), v)
    assert np.abs(_hessian_product(body, v) - expected).max() <= 1e-12 * np.abs(expected).max()


def test_the_rotated_rest_product_equals_the_corotated_rest_stiffness_times_the_vector():
    body = _body("stable_neo_hookean")
    v = np.random.default_rng(2).standard_normal(body.n_dofs)
    rotations = body.compute_element_rotations()
    expected = _apply(body, body.corotated_rest_hessians(), v)
    got = ElementStiffnessOperator(body.element, body.element.rotated_rest_stiffness(rotations), scale=0.5) @ v
    assert np.abs(got - 0.5 * expected).max() <= 1e-12 * np.abs(expected).max()


def test_combined_stiffnesses_apply_the_sum_of_their_matrices():
    body = _body("stable_neo_hookean")
    v = np.random.default_rng(3).standard_normal(body.n_dofs)
    rotations = body.compute_element_rotations()
    expected = _apply(body, body.element_hessians() + 0.25 * body.corotated_rest_hessians(), v)
    el = body.element
    combined = el.combine_stiffness(1.0, el.stiffness(), 0.25, el.rotated_rest_stiffness(rotations),
                                    el.stiffness_buffer())
    assert np.abs(el.stress_product(v, combined) - expected).max() <= 1e-12 * np.abs(expected).max()


def test_quadratic_bodies_have_no_matrix_free_products():
    from softsim.mesh import to_quadratic
    mesh = to_quadratic(softsim.box_mesh((0, 0, 0), (0.02, 0.01, 0.01), (2, 1, 1)))
    body = SoftBody(mesh, Material(1e6, 0.3, 1000.0))
    assert not body.element.has_products
    with pytest.raises(NotImplementedError, match="linear tets"):
        _hessian_product(body, np.zeros(body.n_dofs))


def test_the_one_pass_stiffness_sum_equals_the_combined_stiffnesses():
    """Elasticity plus a corotated rest stiffness in one kernel (an implicit step with Rayleigh
    damping) gives the sum of the two stiffnesses made apart, entry by entry."""
    body = _body("stable_neo_hookean")
    body.displacements = 1e-3 * np.random.default_rng(4).standard_normal((body.n_vertices, 3))
    rotations = body.compute_element_rotations()
    el = body.element
    apart = el.combine_stiffness(2.0, el.stiffness(), 0.25, el.rotated_rest_stiffness(rotations),
                                 el.stiffness_buffer()).to_numpy()
    fused = el.stiffness_sum(2.0, 0.25, el.rotated_rest_stiffness(rotations), el.stiffness_buffer()).to_numpy()
    assert np.abs(fused - apart).max() <= 1e-14 * np.abs(apart).max()
