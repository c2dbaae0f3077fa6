"""Shape functions of the linear (4-node) and quadratic (10-node) tetrahedron, in NumPy.

Points in a tetrahedron are given by their barycentric coordinates ``L = (L0, L1, L2, L3)``
(summing to 1); the reference coordinates are ``xi = (L1, L2, L3)``. The quadratic element's
nodes follow VTK_QUADRATIC_TETRA (meshio ``"tetra10"``): corners 0, 1, 2, 3, then one node in
the middle of each edge of :data:`TET10_EDGES` = (0,1), (1,2), (0,2), (0,3), (1,3), (2,3).

* corner ``i``:           ``N_i = L_i (2 L_i - 1)``
* mid-edge node of (i,j): ``N_ij = 4 L_i L_j``

The map ``x(xi) = sum_a N_a(xi) x_a`` is straight (affine) when every mid-edge node sits at its
edge's midpoint, curved otherwise; its Jacobian ``J = dx/dxi`` is then linear in ``xi`` and
``det J`` a cubic. :func:`jacobian_determinants` evaluates ``det J`` at chosen points
(:data:`JACOBIAN_CHECK_POINTS` by default): that is how curved elements are checked for
inversion (:class:`~softsim.mesh.tetmesh.TetMesh`, :func:`~softsim.mesh.quadratic.to_quadratic`).
"""
from __future__ import annotations

import numpy as np

#: The corner pair of each mid-edge node 4..9 of a 10-node tet (VTK_QUADRATIC_TETRA order).
TET10_EDGES = np.array([[0, 1], [1, 2], [0, 2], [0, 3], [1, 3], [2, 3]])

#: Local node index (0..9) of the node between local corners i and j (or i itself when i == j).
TET10_EDGE_NODE = np.full((4, 4), -1, dtype=np.int64)
for _k, (_i, _j) in enumerate(TET10_EDGES):
    TET10_EDGE_NODE[_i, _j] = TET10_EDGE_NODE[_j, _i] = 4 + _k
for _i in range(4):
    TET10_EDGE_NODE[_i, _i] = _i

#: Barycentric coordinates of the 10 nodes of the quadratic tet.
TET10_NODES_BARY = np.vstack([np.eye(4), 0.5 * (np.eye(4)[TET10_EDGES[:, 0]] + np.eye(4)[TET10_EDGES[:, 1]])])

#: Permutation of the 10 local nodes that swaps corners 1 and 2 (flips the orientation).
TET10_FLIP = np.array([0, 2, 1, 3, 6, 5, 4, 7, 9, 8])


def _perms(*values) -> np.ndarray:
    """All distinct permutations of a barycentric 4-tuple."""
    from itertools import permutations
    return np.array(sorted(set(permutations(values))), dtype=float)


#: Stroud's 5-point rule T3:3-1, exact for cubics: (barycentric points (5, 4), weights summing
#: to 1; multiply by the tet's volume). Used for the exact volume of curved 10-node tets (det J
#: is a cubic).
CUBIC_RULE = (np.vstack([np.full((1, 4), 0.25), _perms(0.5, 1 / 6, 1 / 6, 1 / 6)]),
              np.array([-0.8, 0.45, 0.45, 0.45, 0.45]))

#: The 4-point rule exact for quadratics (a = (5 + 3 sqrt 5) / 20, b = (5 - sqrt 5) / 20).
QUADRATIC_RULE = (_perms((5 + 3 * np.sqrt(5)) / 20, *(3 * [(5 - np.sqrt(5)) / 20])), np.full(4, 0.25))

#: Where a curved tet's ``det J`` is checked: the 10 nodes, the centroid, the 4 face centroids,
#: the points of :data:`QUADRATIC_RULE` and of :data:`CUBIC_RULE` (23 points). ``det J`` is a
#: cubic, so this is a sampling (as in every FE code), not a proof; it includes the corners,
#: where a snapped mid-edge node first inverts an element.
JACOBIAN_CHECK_POINTS = np.unique(np.round(np.vstack([
    TET10_NODES_BARY, np.full((1, 4), 0.25), _perms(0.0, 1 / 3, 1 / 3, 1 / 3), QUADRATIC_RULE[0], CUBIC_RULE[0]]),
    15), axis=0)


def p2_shape(bary) -> np.ndarray:
    """The 10 quadratic shape functions at barycentric points ``bary`` (..., 4) → (..., 10).

    They sum to 1 and reproduce every quadratic polynomial of the position exactly.
    """
    L = np.asarray(bary, dtype=float)
    corners = L * (2.0 * L - 1.0)
    edges = 4.0 * L[..., TET10_EDGES[:, 0]] * L[..., TET10_EDGES[:, 1]]
    return np.concatenate([corners, edges], axis=-1)


def p2_shape_bary_gradients(bary) -> np.ndarray:
    """``dN_a / dL_k`` of the 10 shape functions w.r.t. the 4 barycentric coordinates, (..., 10, 4)."""
    L = np.asarray(bary, dtype=float)
    out = np.zeros(L.shape[:-1] + (10, 4))
    for i in range(4):
        out[..., i, i] = 4.0 * L[..., i] - 1.0
    for k, (i, j) in enumerate(TET10_EDGES):
        out[..., 4 + k, i] = 4.0 * L[..., j]
        out[..., 4 + k, j] = 4.0 * L[..., i]
    return out


def p2_shape_gradients(bary) -> np.ndarray:
    """``dN_a / dxi_k`` w.r.t. the reference coordinates ``xi = (L1, L2, L3)`` (L0 = 1 - sum),
    shape (..., 10, 3)."""
    g = p2_shape_bary_gradients(bary)
    return g[..., 1:] - g[..., :1]


def jacobians(nodes, bary) -> np.ndarray:
    """``J = dx/dxi`` of quadratic tets at barycentric points.

    Parameters
    ----------
    nodes : (m, 10, 3) float array
        Node positions of each tet (m).
    bary : (q, 4) float array
        Barycentric points.

    Returns
    -------
    (m, q, 3, 3) array
        ``J[e, p, c, k] = d x_c / d xi_k`` of tet ``e`` at point ``p``.
    """
    dN = p2_shape_gradients(np.asarray(bary, dtype=float).reshape(-1, 4))  # (q, 10, 3)
    return np.einsum("mac,qak->mqck", np.asarray(nodes, dtype=float), dN)


def jacobian_determinants(nodes, bary=None) -> np.ndarray:
    """``det J`` of quadratic tets at barycentric points (default :data:`JACOBIAN_CHECK_POINTS`),
    shape (m, q); six times the volume for a straight tet, positive for a valid one (m³)."""
    return np.linalg.det(jacobians(nodes, JACOBIAN_CHECK_POINTS if bary is None else bary))


def straight_midpoints(corners) -> np.ndarray:
    """The 6 edge midpoints (m, 6, 3) of tets given by their corners (m, 4, 3), in TET10 order."""
    corners = np.asarray(corners, dtype=float)
    return 0.5 * (corners[:, TET10_EDGES[:, 0]] + corners[:, TET10_EDGES[:, 1]])
