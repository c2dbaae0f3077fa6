"""Embedding of points in a tetrahedral mesh: containing tet and barycentric weights."""
import numpy as np

from ..errors import ActuationError


def barycentric_coordinates(mesh, points, chunk=256):
    """For each point, the tet that contains it and its four barycentric weights.

    Parameters
    ----------
    mesh : TetMesh
    points : (p, 3) array in metres (rest configuration)

    Returns
    -------
    tets : (p,) int array
    weights : (p, 4) float array (sum to 1, all >= 0 up to round-off)
    outside : (p,) float array
        How far outside its best tet each point is, as the most negative weight (0 if inside).
    """
    points = np.atleast_2d(np.asarray(points, float))
    X = mesh.vertices[mesh.tets]                       # (m, 4, 3)
    T = np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1))  # (m, 3, 3)
    Tinv = np.linalg.inv(T)
    best_tet = np.zeros(len(points), dtype=np.int64)
    best_w = np.zeros((len(points), 4))
    best_min = np.full(len(points), -np.inf)
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk]
        lam = np.einsum("mij,pmj->pmi", Tinv, p[:, None, :] - X[None, :, 0, :])  # (p, m, 3)
        w = np.concatenate([1.0 - lam.sum(axis=2, keepdims=True), lam], axis=2)  # (p, m, 4)
        wmin = w.min(axis=2)
        k = np.argmax(wmin, axis=1)
        best_tet[s:s + chunk] = k
        best_w[s:s + chunk] = w[np.arange(len(p)), k]
        best_min[s:s + chunk] = wmin[np.arange(len(p)), k]
    return best_tet, best_w, np.minimum(best_min, 0.0)


def embed_points(mesh, points, tolerance=1e-6, what="point"):
    """Barycentric embedding that raises :class:`ActuationError` for a point outside the body.

    A point counts as inside when its most negative barycentric weight is above ``-tolerance``.
    """
    tets, weights, outside = barycentric_coordinates(mesh, points)
    bad = np.flatnonzero(outside < -tolerance)
    if len(bad):
        j = int(bad[0])
        p = np.asarray(points, float)[j] * 1e3
        raise ActuationError(f"{what} {j} at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) mm lies outside the body "
                             f"({len(bad)} point(s) outside)")
    weights = np.clip(weights, 0.0, None)
    weights /= weights.sum(axis=1, keepdims=True)
    return tets, weights
