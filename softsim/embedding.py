"""Points embedded in a tetrahedral mesh: they move with the material around them.

:class:`EmbeddedPoints` is the one way softsim attaches points to a body -- the cables' eyelets
and anchors today, and pressure-surface nodes, markers and sensors alike. Each point is embedded
at rest in the tet that contains it (barycentric weights), and optionally spread over the
material within a radius with weights corrected to reproduce linear fields exactly, so the point
follows every affine (in particular every rigid) motion of the body exactly. Its current position
is linear in the vertex positions, ``p = W x``; :meth:`EmbeddedPoints.jacobian` gives that map as a
sparse matrix for the Jacobians of anything that depends on the points, and its transpose spreads
a force on the points over the nodes (work-consistent: ``f · (W x) = (Wᵀ f) · x``).

On a quadratic mesh (10-node tets) a point is located by the barycentric coordinates of the
straight tets through the corners, then, in a curved tet (boundary mid-edge nodes snapped to the
surface), by Newton's method on the curved map ``x(ξ) = Σ N_a(ξ) x_a``; its weights are the 10
quadratic shape functions there, so every field the element represents (every quadratic one in a
straight tet) is interpolated exactly, and a spread point's weights are corrected to reproduce
quadratic fields (1, X, X Xᵀ: 10 moments) instead of linear ones.
"""
import numpy as np
import scipy.sparse as sp

from .errors import ActuationError, MeshError
from .mesh.shape_functions import p2_shape, p2_shape_gradients, straight_midpoints

#: Straight-tet candidates tried per point in a curved quadratic mesh (best corner barycentrics first).
CURVED_CANDIDATES = 4


class PointOutsideMeshError(MeshError, ActuationError):
    """A point to embed lies outside the mesh (a :class:`~softsim.errors.MeshError`, and an
    :class:`~softsim.errors.ActuationError` as cables have always raised)."""


def barycentric_coordinates(mesh, points, chunk=256):
    """For each point, the tet that contains it and its four barycentric weights.

    Parameters
    ----------
    mesh : TetMesh
        Linear or quadratic. In a quadratic mesh's curved tets the "barycentric" coordinates are
        the element's natural coordinates ``L`` (``x(L) = Σ N_a(L) x_a``), found by Newton's method.
    points : (p, 3) array in metres (rest configuration)

    Returns
    -------
    tets : (p,) int array
    weights : (p, 4) float array (sum to 1, all >= 0 up to round-off)
    outside : (p,) float array
        How far outside its best tet each point is, as the most negative weight (0 if inside).
    """
    points = np.atleast_2d(np.asarray(points, float))
    if mesh.order == 2 and _curved(mesh).any():
        return _curved_coordinates(mesh, points, chunk)
    X = mesh.vertices[mesh.corner_tets]                # (m, 4, 3)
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


def _curved(mesh) -> np.ndarray:
    """Which tets of a quadratic mesh are curved (a mid-edge node off its edge's midpoint)."""
    x = mesh.vertices[mesh.tets]
    size = max(float(np.ptp(mesh.vertices, axis=0).max()), 1e-300)
    return np.abs(x[:, 4:] - straight_midpoints(x[:, :4])).max(axis=(1, 2)) > 1e-12 * size


def _straight_candidates(mesh, points, k, chunk):
    """The k tets with the largest smallest corner barycentric weight for each point, (p, k),
    best first."""
    X = mesh.vertices[mesh.corner_tets]
    Tinv = np.linalg.inv(np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1)))
    k = min(k, len(X))
    out = np.zeros((len(points), k), dtype=np.int64)
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk]
        lam = np.einsum("mij,pmj->pmi", Tinv, p[:, None, :] - X[None, :, 0, :])
        wmin = np.minimum(1.0 - lam.sum(axis=2), lam.min(axis=2))  # (p, m)
        part = np.argpartition(-wmin, k - 1, axis=1)[:, :k]
        order = np.argsort(-np.take_along_axis(wmin, part, axis=1), axis=1, kind="stable")
        out[s:s + chunk] = np.take_along_axis(part, order, axis=1)
    return out


def natural_coordinates(nodes, points, iterations=30):
    """Natural coordinates ``L`` (p, 4) with ``Σ N_a(L) nodes[:, a] = points`` in 10-node tets.

    Parameters
    ----------
    nodes : (p, 10, 3) array
        The nodes of the tet each point is sought in, m.
    points : (p, 3) array
        The points, m.
    iterations : int
        Most Newton iterations.

    Returns
    -------
    (p, 4) array
        ``L`` (summing to 1; a negative weight: outside the tet). Newton's method starts from the
        barycentric coordinates in the straight tet of the corners (exact when the tet is
        straight) and stops when ``|x(L) - p| <= 1e-13 ×`` the tet's size for every point.
    """
    nodes, points = np.asarray(nodes, float), np.asarray(points, float)
    T = np.transpose(nodes[:, 1:4] - nodes[:, :1], (0, 2, 1))
    xi = np.linalg.solve(T, (points - nodes[:, 0])[..., None])[..., 0]
    size = np.linalg.norm(np.ptp(nodes, axis=1), axis=1)
    for _ in range(iterations):
        L = np.concatenate([1.0 - xi.sum(axis=1, keepdims=True), xi], axis=1)
        residual = points - np.einsum("pa,pac->pc", p2_shape(L), nodes)
        if np.all(np.linalg.norm(residual, axis=1) <= 1e-13 * size):
            break
        J = np.einsum("pac,pak->pck", nodes, p2_shape_gradients(L))
        xi = xi + np.linalg.solve(J, residual[..., None])[..., 0]
    return np.concatenate([1.0 - xi.sum(axis=1, keepdims=True), xi], axis=1)


def _curved_coordinates(mesh, points, chunk):
    """`barycentric_coordinates` in a quadratic mesh with curved tets: candidates by their corner
    barycentrics, Newton on each candidate's map, the candidate with the largest smallest weight
    kept (the first, i.e. the straight search's choice, on ties)."""
    tets, coords, outside = _best_candidate(mesh, points, CURVED_CANDIDATES, chunk)
    retry = np.flatnonzero(outside < 0)  # in a curved bulge beyond the first candidates: look wider
    if len(retry):
        found = _best_candidate(mesh, points[retry], 4 * CURVED_CANDIDATES, chunk)
        better = found[2] > outside[retry]
        for mine, theirs in zip((tets, coords, outside), found):
            mine[retry[better]] = theirs[better]
    return tets, coords, outside


def _best_candidate(mesh, points, k, chunk):
    candidates = _straight_candidates(mesh, points, k, chunk)  # (p, k)
    p, k = candidates.shape
    nodes = mesh.vertices[mesh.tets[candidates.ravel()]]       # (p k, 10, 3)
    L = natural_coordinates(nodes, np.repeat(points, k, axis=0)).reshape(p, k, 4)
    wmin = L.min(axis=2)
    best = np.argmax(wmin, axis=1)
    rows = np.arange(p)
    return candidates[rows, best], L[rows, best], np.minimum(wmin[rows, best], 0.0)


def embed_points(mesh, points, tolerance=1e-6, what="point"):
    """Barycentric embedding that raises :class:`PointOutsideMeshError` for a point outside the body.

    A point counts as inside when its most negative barycentric weight is above ``-tolerance``.

    Returns
    -------
    tets : (p,) int array
    weights : (p, 4) float array, non-negative, each row summing to 1 (barycentric coordinates;
        natural coordinates ``L`` in a curved quadratic tet)
    """
    tets, weights, outside = barycentric_coordinates(mesh, points)
    bad = np.flatnonzero(outside < -tolerance)
    if len(bad):
        j = int(bad[0])
        p = np.asarray(points, float)[j] * 1e3
        raise PointOutsideMeshError(f"{what} {j} at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) mm lies outside the body "
                                    f"({len(bad)} point(s) outside)")
    weights = np.clip(weights, 0.0, None)
    weights /= weights.sum(axis=1, keepdims=True)
    return tets, weights


class EmbeddedPoints:
    """Points embedded in the rest configuration of a tetrahedral mesh.

    Parameters
    ----------
    mesh : TetMesh
        The body's rest mesh (metres), linear or quadratic (10-node tets).
    points : (p, 3) array
        Rest positions of the points, m. Each must lie inside the mesh.
    radius : float or (p,) array
        0 (default): each point moves with the tet that contains it (barycentric weights; the 10
        quadratic shape functions at the point in a quadratic mesh). A positive radius (m; one for
        all points or one per point) spreads a point over the vertices within that radius
        (weights 1 − d/r, as much in total as the element part), then corrects the weights by
        the smallest change that makes them reproduce linear fields (Σ w = 1, Σ w X = P) -- on a
        quadratic mesh quadratic fields (also Σ w X Xᵀ = P Pᵀ) -- so the point still follows
        any affine motion exactly.
    tolerance : float
        A point is inside when its most negative barycentric weight is above ``-tolerance``.
    what : str
        What the points are, for error messages ("cable point", "marker", ...).

    Attributes
    ----------
    rest_points : (p, 3) ndarray
        The embedded points at rest, m.
    tets : (p,) ndarray
        The tet containing each point.
    barycentric : (p, 4) ndarray
        Barycentric weights of each point in its tet (natural coordinates in a curved one).
    shape_weights : (p, 4) or (p, 10) ndarray
        The element's shape functions at each point (``barycentric`` itself for linear tets).
    vertices : (k,) ndarray
        The mesh vertices the points depend on (sorted).
    weights : (p, k) ndarray
        ``positions(x) = weights @ x[vertices]``; each row sums to 1.
    dofs : (3k,) ndarray
        The degrees of freedom (``3 * vertex + axis``) of ``vertices``.
    local_matrix : (3p, 3k) scipy.sparse.csr_matrix
        ``weights ⊗ I₃``: maps the flattened positions of ``vertices`` to the flattened points.

    Raises
    ------
    PointOutsideMeshError
        For a point outside the mesh (the message gives its index and position in mm).
    ValueError
        For malformed points or radii.

    Examples
    --------
    >>> import numpy as np
    >>> from softsim.embedding import EmbeddedPoints
    >>> from softsim.mesh import box_mesh
    >>> mesh = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))    # 20 mm x 10 mm x 10 mm
    >>> markers = EmbeddedPoints(mesh, [[0.005, 0.005, 0.005], [0.015, 0.002, 0.008]], what="marker")
    >>> x = mesh.vertices + [0.001, 0.0, 0.0]                          # translate 1 mm along x
    >>> np.allclose(markers.positions(x), markers.rest_points + [0.001, 0.0, 0.0])
    True
    >>> markers.jacobian().shape                                       # (3 p, 3 n)
    (6, 36)
    >>> EmbeddedPoints(mesh, [[0.03, 0.0, 0.0]], what="marker")
    Traceback (most recent call last):
    ...
    softsim.embedding.PointOutsideMeshError: marker 0 at (30.000, 0.000, 0.000) mm lies outside the body (1 point(s) outside)
    """

    def __init__(self, mesh, points, radius=0.0, tolerance=1e-6, what="point"):
        points = np.atleast_2d(np.asarray(points, float))
        if points.ndim != 2 or points.shape[1] != 3 or not np.all(np.isfinite(points)):
            raise ValueError(f"{what}s must be a finite (p, 3) array of positions in m, got shape {points.shape}")
        p = len(points)
        radius = np.asarray(radius, float)
        if not (radius.ndim <= 1 and (radius.ndim == 0 or len(radius) == p) and np.all(np.isfinite(radius))
                and np.all(radius >= 0)):
            raise ValueError(f"{what} radius must be one radius >= 0 m or one per point ({p}), got {radius!r}")
        self.mesh, self.what = mesh, what
        self.n_vertices = mesh.n_vertices
        self.rest_points = points.copy()
        self.tets, self.barycentric = tets, w = embed_points(mesh, points, tolerance=tolerance, what=what)
        if mesh.order == 2:
            w = p2_shape(w)  # the quadratic shape functions: corner ones negative inside the tet
        self.shape_weights = w
        rows = [np.repeat(np.arange(p), w.shape[1])]
        cols = [mesh.tets[tets].ravel()]
        vals = [w.ravel()]
        radius = np.broadcast_to(radius, (p,))
        self.radius = radius
        if np.any(radius > 0):
            # spread each point over the material within its radius (weights 1 - d/r, as much in
            # total as the barycentric part), so its force does not concentrate on one tet
            d = np.linalg.norm(mesh.vertices[None, :, :] - points[:, None, :], axis=2)   # (p, n)
            j, v = np.nonzero(d < radius[:, None])
            radial = 1.0 - d[j, v] / radius[j]
            radial /= np.bincount(j, radial, minlength=p)[j]
            rows.append(j), cols.append(v), vals.append(radial)
        rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        self.vertices, inv = np.unique(cols, return_inverse=True)
        A = np.zeros((p, len(self.vertices)))  # points = A @ vertex positions
        np.add.at(A, (rows, inv.ravel()), vals)
        A /= A.sum(axis=1, keepdims=True)
        if np.any(radius > 0):
            # the smallest change of the weights that makes them reproduce linear fields
            # (Σ w = 1, Σ w X = P), so the points follow rigid motions of the body exactly
            X = mesh.vertices[self.vertices]
            for j in range(p):
                nz = np.flatnonzero(A[j])
                if mesh.order == 2 and radius[j] <= 0:
                    continue  # the shape functions alone: exact already
                if mesh.order == 2:
                    # quadratic fields: the moments 1, X, X Xᵀ about the point, scaled by its radius
                    # (the element's 10 nodes are among nz, so M has full rank)
                    Y = (X[nz] - points[j]) / max(radius[j], 1e-300)
                    iu = np.triu_indices(3)
                    M = np.vstack([np.ones(len(nz)), Y.T, (Y[:, :, None] * Y[:, None, :])[:, iu[0], iu[1]].T])
                    b = np.concatenate([[1.0], np.zeros(9)])
                else:
                    M = np.vstack([np.ones(len(nz)), X[nz].T])              # (4, k)
                    b = np.concatenate([[1.0], points[j]])
                A[j, nz] += M.T @ np.linalg.lstsq(M @ M.T, b - M @ A[j, nz], rcond=None)[0]
        self.weights = A
        self.dofs = (3 * self.vertices[:, None] + np.arange(3)).ravel()
        self.local_matrix = sp.csr_matrix(np.kron(A, np.eye(3)))  # (3p, 3k)

    def __len__(self):
        return len(self.weights)

    def positions(self, x) -> np.ndarray:
        """Current positions of the points, (p, 3) m, for vertex positions ``x`` (n, 3) m."""
        return self.weights @ np.asarray(x)[self.vertices]

    def matrix(self) -> sp.csr_matrix:
        """The (p, n) sparse map from all vertex positions to the points: ``positions(x) = matrix() @ x``."""
        W = sp.coo_matrix(self.weights)
        return sp.csr_matrix((W.data, (W.row, self.vertices[W.col])), shape=(len(self), self.n_vertices))

    def jacobian(self) -> sp.csr_matrix:
        """∂(points)/∂(dofs): the (3p, 3n) sparse matrix mapping the flattened vertex positions
        (``dof = 3 * vertex + axis``) to the flattened points; constant, since the points are
        linear in the vertices."""
        return sp.kron(self.matrix(), sp.identity(3), format="csr")
