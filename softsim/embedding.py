"""Points embedded in a tetrahedral mesh: they move with the material around them.

:class:`EmbeddedPoints` is the one way softsim attaches points to a body -- the cables' eyelets
and anchors today, and pressure-surface nodes, markers and sensors alike. Each point is embedded
at rest in the tet that contains it (barycentric weights), and optionally spread over the
material within a radius with weights corrected to reproduce linear fields exactly, so the point
follows every affine (in particular every rigid) motion of the body exactly. Its current position
is linear in the vertex positions, ``p = W x``; :meth:`EmbeddedPoints.jacobian` gives that map as a
sparse matrix for the Jacobians of anything that depends on the points.
"""
import numpy as np
import scipy.sparse as sp

from .errors import ActuationError, MeshError


class PointOutsideMeshError(MeshError, ActuationError):
    """A point to embed lies outside the mesh (a :class:`~softsim.errors.MeshError`, and an
    :class:`~softsim.errors.ActuationError` as cables have always raised)."""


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
    """Barycentric embedding that raises :class:`PointOutsideMeshError` for a point outside the body.

    A point counts as inside when its most negative barycentric weight is above ``-tolerance``.

    Returns
    -------
    tets : (p,) int array
    weights : (p, 4) float array, non-negative, each row summing to 1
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
        The body's rest mesh (metres).
    points : (p, 3) array
        Rest positions of the points, m. Each must lie inside the mesh.
    radius : float or (p,) array
        0 (default): each point moves with the tet that contains it (barycentric weights). A
        positive radius (m; one for all points or one per point) spreads a point over the
        vertices within that radius (weights 1 − d/r, as much in total as the barycentric part),
        then corrects the weights by the smallest change that makes them reproduce linear fields
        (Σ w = 1, Σ w X = P), so the point still follows any affine motion exactly.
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
        Barycentric weights of each point in its tet.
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
        rows = [np.repeat(np.arange(p), 4)]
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
