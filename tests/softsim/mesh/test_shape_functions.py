"""Shape functions of the 10-node tet: partition of unity, Kronecker property, quadratic
reproduction, gradients against finite differences, the quadrature rules' exactness."""
from math import factorial

import numpy as np
import pytest

from softsim.mesh.shape_functions import (CUBIC_RULE, JACOBIAN_CHECK_POINTS, QUADRATIC_RULE, TET10_EDGES,
                                          TET10_FLIP, TET10_NODES_BARY, jacobian_determinants, p2_shape,
                                          p2_shape_gradients, straight_midpoints)


def random_bary(rng, k):
    return rng.dirichlet(np.ones(4), size=k)


def test_kronecker_property_at_the_nodes_and_partition_of_unity():
    assert np.allclose(p2_shape(TET10_NODES_BARY), np.eye(10), atol=1e-15)
    bary = random_bary(np.random.default_rng(0), 50)
    assert np.allclose(p2_shape(bary).sum(axis=1), 1.0, atol=1e-14)
    assert np.allclose(p2_shape_gradients(bary).sum(axis=1), 0.0, atol=1e-13)


def test_every_quadratic_of_the_position_is_reproduced_exactly():
    rng = np.random.default_rng(1)
    corners = np.array([[0, 0, 0], [1, 0.1, 0], [0.2, 1, 0], [0.1, 0.2, 1.0]]) + rng.normal(0, 0.05, (4, 3))
    nodes = np.vstack([corners, straight_midpoints(corners[None])[0]])
    A, b, c = rng.normal(size=(3, 3)), rng.normal(size=3), 0.7
    f = lambda x: np.einsum("...i,ij,...j->...", x, A, x) + x @ b + c  # noqa: E731
    bary = random_bary(rng, 40)
    x = bary @ corners
    assert np.allclose(p2_shape(bary) @ f(nodes), f(x), atol=1e-12)


def test_gradients_match_finite_differences():
    rng = np.random.default_rng(2)
    bary = random_bary(rng, 5)
    h = 1e-6
    for k in range(3):  # xi_k = L_{k+1}, L0 = 1 - sum
        step = np.zeros(4)
        step[k + 1], step[0] = h, -h
        fd = (p2_shape(bary + step) - p2_shape(bary - step)) / (2 * h)
        assert np.allclose(p2_shape_gradients(bary)[..., k], fd, atol=1e-8)


@pytest.mark.parametrize("rule, degree", [(QUADRATIC_RULE, 2), (CUBIC_RULE, 3)])
def test_quadrature_rules_integrate_their_degree_exactly(rule, degree):
    points, weights = rule
    assert weights.sum() == pytest.approx(1.0, abs=1e-15)
    for a in range(degree + 1):
        for b in range(degree + 1 - a):
            for c in range(degree + 1 - a - b):
                for d in range(degree + 1 - a - b - c):
                    exact = 6.0 * factorial(a) * factorial(b) * factorial(c) * factorial(d) / factorial(a + b + c + d + 3)
                    value = weights @ (points[:, 0] ** a * points[:, 1] ** b * points[:, 2] ** c * points[:, 3] ** d)
                    assert value == pytest.approx(exact, rel=1e-13), (a, b, c, d)


def test_check_points_include_the_nodes_and_stay_in_the_tet():
    assert len(JACOBIAN_CHECK_POINTS) == 23
    assert np.all(JACOBIAN_CHECK_POINTS >= -1e-15) and np.allclose(JACOBIAN_CHECK_POINTS.sum(axis=1), 1.0)
    for node in TET10_NODES_BARY:
        assert np.any(np.all(np.isclose(JACOBIAN_CHECK_POINTS, node), axis=1))


def test_straight_tet_jacobian_is_six_volumes_and_the_flip_permutation_negates_it():
    corners = np.array([[0, 0, 0], [2.0, 0, 0], [0, 1, 0], [0, 0, 3.0]])
    nodes = np.vstack([corners, straight_midpoints(corners[None])[0]])
    assert np.allclose(jacobian_determinants(nodes[None]), 6.0)
    assert np.allclose(jacobian_determinants(nodes[TET10_FLIP][None]), -6.0)
    # the flipped node list is still a valid 10-node tet: each mid-edge node between its corners
    flipped = nodes[TET10_FLIP]
    assert np.allclose(flipped[4:], 0.5 * (flipped[TET10_EDGES[:, 0]] + flipped[TET10_EDGES[:, 1]]))
