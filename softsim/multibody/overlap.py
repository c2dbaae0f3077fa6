"""Brute-force interpenetration check between the bodies of a :class:`BodySet`: is any vertex of
one body inside an element (corner tetrahedron) of another? Independent of the contact code
(no BVH, no IPC): every vertex against every tetrahedron, vectorised in chunks."""
import numpy as np


def points_in_tets(points, vertices, tets, tol=1e-10, chunk=200_000) -> np.ndarray:
    """Whether each of ``points`` (p, 3) lies inside or on any tetrahedron ``tets`` (m, ≥4) of
    ``vertices`` (barycentric coordinates all ≥ −``tol``: a point on a face shared by two
    elements counts; contact keeps bodies a positive distance apart, far more than ``tol`` × an
    element's size), (p,) bool."""
    P = vertices[tets[:, :4]]                                   # (m, 4, 3)
    T = np.transpose(P[:, 1:] - P[:, :1], (0, 2, 1))            # (m, 3, 3): columns the edges
    Tinv = np.linalg.inv(T)
    inside = np.zeros(len(points), bool)
    rows = max(1, chunk // max(len(tets), 1))
    for a in range(0, len(points), rows):
        q = points[a:a + rows]
        lam = np.einsum("mij,pmj->pmi", Tinv, q[:, None, :] - P[None, :, 0])
        lam0 = 1.0 - lam.sum(axis=2)
        inside[a:a + rows] = np.any((lam0 >= -tol) & np.all(lam >= -tol, axis=2), axis=1)
    return inside


def interpenetrations(body_set, positions=None) -> dict:
    """{(i, j): number of vertices of body i inside (or on) an element of body j} for every
    ordered pair of bodies with any (empty when the bodies are intersection-free), at
    ``positions`` (the set's (n, 3), default its current ones)."""
    x = body_set.positions if positions is None else np.asarray(positions, float)
    lo, hi = [], []
    for k in range(len(body_set.bodies)):
        xk = x[body_set.vertex_slice(k)]
        lo.append(xk.min(axis=0))
        hi.append(xk.max(axis=0))
    found = {}
    for i in range(len(body_set.bodies)):
        for j, b in enumerate(body_set.bodies):
            if i == j or np.any(lo[i] > hi[j]) or np.any(lo[j] > hi[i]):   # boxes apart: nothing inside
                continue
            xi, xj = x[body_set.vertex_slice(i)], x[body_set.vertex_slice(j)]
            near = np.all((xi >= lo[j]) & (xi <= hi[j]), axis=1)
            n = int(points_in_tets(xi[near], xj, b.mesh.corner_tets).sum())
            if n:
                found[(i, j)] = n
    return found
