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
the 10 moments of quadratic fields.

**Eyelets with a radius: a fixed footprint of material.** A point with a radius ``r > 0`` is the
kernel-weighted average of the displacement field over the ball of *material* ``B(P, r) ∩ Ω``
(the rest body), not a spreading over whatever vertices happen to lie within ``r``:

    w_a = Σ_q ω̂_q N_a(X_q),   ω̂_q = ω_q (α + β·(X_q − P)) / Σ_q' ω_q',   ω_q = k(|X_q − P|) · (quadrature weight)

with the kernel ``k(d) = (1 − d²/r²)²`` (:data:`EYELET_KERNEL`) and samples ``X_q`` of a fixed
spherical product rule (:func:`ball_rule`: Gauss–Legendre in ``d``, Gauss–Legendre in ``cos θ``
times a uniform rule in ``φ``); each sample is located in its tet (the point location of
:func:`barycentric_coordinates`) and weighted by that element's shape functions (4 linear or
10 quadratic ones); samples outside the body drop out. The footprint is therefore a property of
the material ball, the same on every mesh, and the weights converge as the mesh is refined.

* The kernel is smooth (C¹: value and slope vanish at ``d = r``), so as a mesh or a body surface
  moves across the edge of the ball the weights change continuously and without kinks, and the
  quadrature converges fast; it is positive inside, so the load never pulls the wrong way. Its
  moments (ball inside the body): ``∫ k = (32π/105) r³``, per-axis second moment ``r²/9``.
* The smallest correction ``α + β·(X − P)`` of the sample weights (least change in
  ``Σ δ_q²/ω_q``: an affine tilt of the kernel) makes ``Σ ω̂ = 1`` and ``Σ ω̂ X_q = P``. By the
  isoparametric identity ``Σ_a N_a(X_q) X_a = X_q`` the point then follows every affine field
  of the body exactly. In a ball inside the body the symmetric rule already has ``Σ ω X = P`` and
  the tilt is round-off; in a ball cut by the surface it moves the footprint's centre from the
  kernel centroid of ``B ∩ Ω`` (:attr:`EmbeddedPoints.kernel_centroids`) back to ``P``.
* **"Exact for quadratic fields" on a quadratic mesh** means: for a displacement field ``u`` that
  is quadratic in ``X`` (which a straight quadratic mesh represents exactly), the point's
  displacement ``Σ w_a u(X_a)`` is the tilted kernel average ``Σ ω̂_q u(X_q)`` of ``u`` itself,
  to round-off: the element interpolation adds nothing, and the only approximation is the
  quadrature in the ball. In a ball inside the body the rule integrates ``k·u`` (a polynomial of
  degree 6) exactly, so the point moves by ``u(P) + (r²/18) Δu`` -- the ball average, not
  ``u(P)``: a ball of material does not follow the curvature of the field at its centre, on any
  mesh. (``radius = 0`` keeps the point eyelet, which interpolates ``u(P)`` exactly.)

Changing any of this changes the physics of every cable: :data:`EYELET_MODEL` names the model
and goes into the inchworm's warm-start library key.
"""
import numpy as np
import scipy.sparse as sp

from .errors import ActuationError, MeshError
from .mesh.shape_functions import p2_shape, p2_shape_gradients, straight_midpoints

#: Straight-tet candidates tried per point in a curved quadratic mesh (best corner barycentrics first).
CURVED_CANDIDATES = 4
#: The kernel of an embedded point with a radius: ``k(d) = (1 − d²/r²)²`` for ``d < r``.
EYELET_KERNEL = "(1 - d^2/r^2)^2"
#: Points of the ball rule (:func:`ball_rule`): radial, polar (``cos θ``); ``2 ×`` polar in ``φ``.
BALL_RADIAL_POINTS, BALL_POLAR_POINTS = 6, 8
#: Samples closer than this (barycentric weight) to their tet count as inside the body.
SAMPLE_TOLERANCE = 1e-9
#: The embedded-point model of a positive radius; part of every cache key that depends on it.
EYELET_MODEL = (f"ball-average/1: kernel {EYELET_KERNEL}, rule {BALL_RADIAL_POINTS}x{BALL_POLAR_POINTS}"
                f"x{2 * BALL_POLAR_POINTS}, affine tilt")


class PointOutsideMeshError(MeshError, ActuationError):
    """A point to embed lies outside the mesh (a :class:`~softsim.errors.MeshError`, and an
    :class:`~softsim.errors.ActuationError` as cables have always raised)."""


def barycentric_coordinates(mesh, points, chunk=256, candidate_tets=None):
    """For each point, the tet that contains it and its four barycentric weights.

    Parameters
    ----------
    mesh : TetMesh
        Linear or quadratic. In a quadratic mesh's curved tets the "barycentric" coordinates are
        the element's natural coordinates ``L`` (``x(L) = Σ N_a(L) x_a``), found by Newton's method.
    points : (p, 3) array in metres (rest configuration)
    chunk : int
        Points searched at a time (memory: ``chunk ×`` the tets searched).
    candidate_tets : (c,) int array, optional
        Search only these tets (e.g. those near the points); default all.

    Returns
    -------
    tets : (p,) int array
    weights : (p, 4) float array (sum to 1, all >= 0 up to round-off)
    outside : (p,) float array
        How far outside its best tet each point is, as the most negative weight (0 if inside).
    """
    points = np.atleast_2d(np.asarray(points, float))
    subset = np.arange(mesh.n_tets) if candidate_tets is None else np.asarray(candidate_tets, np.int64)
    if len(subset) == 0:
        return (np.zeros(len(points), np.int64), np.full((len(points), 4), 0.25), np.full(len(points), -np.inf))
    if mesh.order == 2 and _curved(mesh)[subset].any():
        return _curved_coordinates(mesh, points, chunk, subset)
    tets, weights, outside = _straight_coordinates(mesh.vertices[mesh.corner_tets[subset]], points, chunk)
    return subset[tets], weights, outside


def _straight_coordinates(X, points, chunk):
    """`barycentric_coordinates` among the straight tets of corners ``X`` (m, 4, 3) (local indices)."""
    T = np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1))  # (m, 3, 3)
    Tinv = np.linalg.inv(T)
    best_tet = np.zeros(len(points), dtype=np.int64)
    best_w = np.zeros((len(points), 4))
    best_min = np.full(len(points), -np.inf)
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk]
        d = p[:, None, :] - X[None, :, 0, :]                                      # (p, m, 3)
        lam = d[:, :, :1] * Tinv[None, :, :, 0] + d[:, :, 1:2] * Tinv[None, :, :, 1] + d[:, :, 2:] * Tinv[None, :, :, 2]
        w = np.concatenate([1.0 - lam.sum(axis=2, keepdims=True), lam], axis=2)  # (p, m, 4)
        wmin = np.minimum(np.minimum(w[:, :, 0], w[:, :, 1]), np.minimum(w[:, :, 2], w[:, :, 3]))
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


def _straight_candidates(mesh, points, k, chunk, subset):
    """The k tets of ``subset`` with the largest smallest corner barycentric weight for each
    point, (p, k) local indices into ``subset``, best first."""
    X = mesh.vertices[mesh.corner_tets[subset]]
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


def _curved_coordinates(mesh, points, chunk, subset):
    """`barycentric_coordinates` in a quadratic mesh with curved tets: candidates by their corner
    barycentrics, Newton on each candidate's map, the candidate with the largest smallest weight
    kept (the first, i.e. the straight search's choice, on ties)."""
    tets, coords, outside = _best_candidate(mesh, points, CURVED_CANDIDATES, chunk, subset)
    retry = np.flatnonzero(outside < 0)  # in a curved bulge beyond the first candidates: look wider
    if len(retry):
        found = _best_candidate(mesh, points[retry], 4 * CURVED_CANDIDATES, chunk, subset)
        better = found[2] > outside[retry]
        for mine, theirs in zip((tets, coords, outside), found):
            mine[retry[better]] = theirs[better]
    return tets, coords, outside


def _best_candidate(mesh, points, k, chunk, subset):
    candidates = subset[_straight_candidates(mesh, points, k, chunk, subset)]  # (p, k) global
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


def ball_rule(radial_points=BALL_RADIAL_POINTS, polar_points=BALL_POLAR_POINTS):
    """The quadrature of an embedded point's ball: unit-ball samples and kernel-weighted weights.

    A product rule in spherical coordinates: Gauss–Legendre in the radius ``s = d / r`` on
    [0, 1] (``radial_points``), Gauss–Legendre in ``cos θ`` (``polar_points``) and a uniform rule
    of ``2 × polar_points`` angles in ``φ``. It integrates ``k(s) f(X)`` over the unit ball with
    the kernel ``k = (1 − s²)²`` of :data:`EYELET_KERNEL` included in the weights, exactly for
    polynomials ``f`` of degree up to ``min(2 radial_points − 7, 2 polar_points − 1)`` (5 and 15
    by default: ``k·u`` of a quadratic ``u`` is integrated exactly), and it is symmetric under
    ``X → −X`` (so its first moments vanish).

    Parameters
    ----------
    radial_points, polar_points : int
        Points in ``s`` and in ``cos θ`` (>= 1).

    Returns
    -------
    samples : (S, 3) ndarray
        Points in the unit ball (multiply by the radius, m, and add the centre).
    weights : (S,) ndarray
        ``k(s) ×`` the rule's weights (multiply by ``r³``); they sum to ``∫ k = 32π/105``.
    """
    if int(radial_points) < 1 or int(polar_points) < 1:
        raise ValueError(f"the ball rule needs >= 1 radial and polar points, got {radial_points}, {polar_points}")
    s, ws = np.polynomial.legendre.leggauss(int(radial_points))
    s, ws = 0.5 * (s + 1.0), 0.5 * ws * (0.5 * (s + 1.0)) ** 2 * (1.0 - (0.5 * (s + 1.0)) ** 2) ** 2
    mu, wmu = np.polynomial.legendre.leggauss(int(polar_points))
    n_phi = 2 * int(polar_points)
    phi = 2 * np.pi * (np.arange(n_phi) + 0.5) / n_phi
    sin = np.sqrt(1.0 - mu ** 2)
    directions = np.stack([np.outer(sin, np.cos(phi)), np.outer(sin, np.sin(phi)),
                           np.outer(mu, np.ones(n_phi))], axis=-1).reshape(-1, 3)
    w_dir = np.repeat(wmu, n_phi) * (2 * np.pi / n_phi)
    samples = (s[:, None, None] * directions[None]).reshape(-1, 3)
    weights = (ws[:, None] * w_dir[None]).ravel()
    return samples, weights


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
        all points or one per point) makes the point the kernel-weighted average of the
        displacement over the ball of material ``B(P, r) ∩ Ω`` (see the module docstring: kernel
        ``(1 − d²/r²)²``, the quadrature of :func:`ball_rule`, the affine tilt that makes the
        point follow every affine field exactly). The footprint is the same on every mesh.
    tolerance : float
        A point is inside when its most negative barycentric weight is above ``-tolerance``.
    what : str
        What the points are, for error messages ("cable point", "marker", ...).
    rule : (samples, weights), optional
        The unit-ball quadrature (default :func:`ball_rule` ``()``).

    Attributes
    ----------
    rest_points : (p, 3) ndarray
        The embedded points at rest, m.
    radius : (p,) ndarray
        Each point's radius, m (0: a point).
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
    kernel_fractions : (p,) ndarray
        Share of the kernel's integral inside the body (1 for a ball inside it and for a point
        without radius; 1/2 for a ball cut through its centre by a flat face).
    kernel_centroids : (p, 3) ndarray
        Kernel-weighted centroid of ``B(P, r) ∩ Ω`` before the tilt, m (``P`` for a ball inside).
    samples : list of (X (s, 3) m, ω̂ (s,)) per point
        The ball's samples inside the body and their tilted weights (summing to 1); empty arrays
        for a point without radius.

    Raises
    ------
    PointOutsideMeshError
        For a point outside the mesh (the message gives its index and position in mm).
    ValueError
        For malformed points or radii.
    MeshError
        For a ball with (almost) no material sampled in it.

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

    def __init__(self, mesh, points, radius=0.0, tolerance=1e-6, what="point", rule=None):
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
        self.radius = radius = np.array(np.broadcast_to(radius, (p,)))
        self.kernel_fractions = np.ones(p)
        self.kernel_centroids = points.copy()
        self.samples = [(np.zeros((0, 3)), np.zeros(0))] * p
        rows = [np.repeat(np.arange(p), w.shape[1])]
        cols = [mesh.tets[tets].ravel()]
        vals = [w.ravel()]
        balls = np.flatnonzero(radius > 0)
        if len(balls):
            keep = np.ones(len(rows[0]), bool)
            keep[np.isin(rows[0], balls)] = False  # a ball's point is its ball average alone
            rows, cols, vals = [rows[0][keep]], [cols[0][keep]], [vals[0][keep]]
            unit, unit_w = ball_rule() if rule is None else (np.asarray(rule[0], float), np.asarray(rule[1], float))
            node_xyz = mesh.vertices[mesh.tets]                       # (m, n_nodes, 3)
            lo, hi = node_xyz.min(axis=1), node_xyz.max(axis=1)
            if mesh.order == 2:  # a curved tet may bulge out of its nodes' box (snaps are <= 1/4 edge)
                grow = 0.25 * (hi - lo).max(axis=1, keepdims=True)
                lo, hi = lo - grow, hi + grow
            for j in balls:
                v, wv = self._ball_weights(mesh, points[j], radius[j], unit, unit_w, lo, hi, j)
                rows.append(np.full(len(v), j)), cols.append(v), vals.append(wv)
        rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        self.vertices, inv = np.unique(cols, return_inverse=True)
        A = np.zeros((p, len(self.vertices)))  # points = A @ vertex positions
        np.add.at(A, (rows, inv.ravel()), vals)
        A /= A.sum(axis=1, keepdims=True)  # (sums are 1 to round-off already)
        self.weights = A
        self.dofs = (3 * self.vertices[:, None] + np.arange(3)).ravel()
        self.local_matrix = sp.csr_matrix(np.kron(A, np.eye(3)))  # (3p, 3k)

    def _ball_weights(self, mesh, centre, r, unit, unit_w, lo, hi, j):
        """Node indices and weights of point ``j``'s ball average (see the module docstring)."""
        near = np.flatnonzero(np.all((lo <= centre + r) & (hi >= centre - r), axis=1))
        X = centre + r * unit
        tets, L, outside = barycentric_coordinates(mesh, X, candidate_tets=near)
        inside = outside >= -SAMPLE_TOLERANCE
        total = unit_w.sum()
        fraction = unit_w[inside].sum() / total
        if inside.sum() < 4 or fraction < 1e-3:
            raise MeshError(f"{self.what} {j} at ({', '.join(f'{c * 1e3:.3f}' for c in centre)}) mm: its "
                            f"{r * 1e3:g} mm ball holds too little material ({inside.sum()} of {len(X)} samples, "
                            f"{100 * fraction:.2g} % of the kernel) to average over; use radius 0 or move the point inward")
        tets, L, omega = tets[inside], np.clip(L[inside], 0.0, None), unit_w[inside] / unit_w[inside].sum()
        L /= L.sum(axis=1, keepdims=True)
        N = p2_shape(L) if mesh.order == 2 else L
        nodes = mesh.tets[tets]                                         # (s, n_nodes)
        Xs = np.einsum("sa,sac->sc", N, mesh.vertices[nodes])           # the samples as the mesh maps them
        y = (Xs - centre) / r
        m = omega @ y
        C = (omega[:, None] * y).T @ y
        self.kernel_fractions[j] = fraction
        self.kernel_centroids[j] = centre + r * m
        # the affine tilt ω̂ = ω (α + β·y): Σ ω̂ = 1, Σ ω̂ y = 0 (least Σ δ²/ω)
        cov = C - np.outer(m, m)
        try:
            beta = -np.linalg.solve(cov, m)
        except np.linalg.LinAlgError:
            raise MeshError(f"{self.what} {j}: the material in its ball is flat (no 3-D spread); use radius 0") from None
        omega_hat = omega * (1.0 - beta @ m + y @ beta)
        self.samples[j] = (Xs, omega_hat)
        return nodes.ravel(), (omega_hat[:, None] * N).ravel()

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
