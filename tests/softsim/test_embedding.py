"""EmbeddedPoints: points embedded in the rest mesh follow the body -- linear displacement fields
exactly at the points (barycentric weights are exact for linear fields), rigid and affine motions
exactly also when averaged over a ball of material, the sparse map agrees with positions(), and a
point outside the mesh is refused with its position named.

A point with a radius is the kernel average of the displacement over the ball B(P, r) ∩ Ω: its
footprint is a property of the material, so its weights converge as the mesh is refined (section
"ball eyelets" below)."""
import numpy as np
import pytest

from softsim.embedding import EmbeddedPoints, PointOutsideMeshError
from softsim.errors import ActuationError, MeshError
from softsim.mesh import box_mesh

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def mesh():
    return box_mesh(hi=(0.04, 0.02, 0.01), divisions=(4, 2, 1))


def interior_points(k=12):
    return np.array([0.002, 0.002, 0.001]) + RNG.random((k, 3)) * np.array([0.036, 0.016, 0.008])


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def test_a_linear_displacement_field_is_reproduced_exactly_at_the_points(mesh):
    P = interior_points()
    emb = EmbeddedPoints(mesh, P)
    G, c = RNG.standard_normal((3, 3)) * 0.1, RNG.standard_normal(3) * 1e-3
    x = mesh.vertices + mesh.vertices @ G.T + c
    assert np.allclose(emb.positions(x), P + P @ G.T + c, rtol=0, atol=1e-15)
    assert np.allclose(emb.positions(mesh.vertices), P, rtol=0, atol=1e-16)
    assert np.allclose(emb.barycentric.sum(axis=1), 1.0) and (emb.barycentric >= 0).all()
    assert emb.weights.shape == (len(P), len(emb.vertices)) and len(emb) == len(P)


@pytest.mark.parametrize("radius", [0.012, [0.008, 0.012, 0.015]])
def test_rigid_motion_is_followed_exactly_with_spreading(mesh, radius):
    P = interior_points(3)
    emb = EmbeddedPoints(mesh, P, radius=radius)
    # the spreading really involves more vertices than the containing tets
    assert len(emb.vertices) > len(np.unique(mesh.tets[emb.tets]))
    R, t = rotation([1.0, 2.0, 0.5], 0.7), np.array([0.01, -0.02, 0.005])
    x = mesh.vertices @ R.T + t
    assert np.allclose(emb.positions(x), P @ R.T + t, rtol=0, atol=1e-15)
    assert np.allclose(emb.weights.sum(axis=1), 1.0)


def test_the_sparse_maps_agree_with_positions(mesh):
    P = interior_points(5)
    emb = EmbeddedPoints(mesh, P, radius=0.005)
    x = mesh.vertices + 1e-3 * RNG.standard_normal(mesh.vertices.shape)
    W, J = emb.matrix(), emb.jacobian()
    assert W.shape == (len(P), mesh.n_vertices) and J.shape == (3 * len(P), 3 * mesh.n_vertices)
    assert np.allclose(W @ x, emb.positions(x), rtol=0, atol=1e-16)
    assert np.allclose(J @ x.ravel(), emb.positions(x).ravel(), rtol=0, atol=1e-16)
    assert np.allclose(emb.local_matrix @ x[emb.vertices].ravel(), emb.positions(x).ravel(), rtol=0, atol=1e-16)
    assert set(J.indices // 3) == set(emb.vertices) and np.array_equal(emb.dofs // 3, np.repeat(emb.vertices, 3))


def test_a_point_outside_the_mesh_raises_naming_it(mesh):
    P = np.array([[0.01, 0.01, 0.005], [0.05, 0.01, 0.005]])
    with pytest.raises(PointOutsideMeshError, match=r"marker 1 at \(50\.000, 10\.000, 5\.000\) mm lies outside"):
        EmbeddedPoints(mesh, P, what="marker")
    assert issubclass(PointOutsideMeshError, MeshError) and issubclass(PointOutsideMeshError, ActuationError)
    with pytest.raises(PointOutsideMeshError):
        EmbeddedPoints(mesh, P, radius=0.02)   # spreading does not rescue an outside point


def test_points_on_the_boundary_are_inside(mesh):
    corners = np.array([[0.0, 0.0, 0.0], [0.04, 0.02, 0.01], [0.02, 0.0, 0.005]])
    emb = EmbeddedPoints(mesh, corners)
    assert np.allclose(emb.positions(mesh.vertices), corners, rtol=0, atol=1e-16)


@pytest.mark.parametrize("points, radius, match", [
    ([[0.01, 0.01]], 0.0, r"\(p, 3\) array"),
    ([[0.01, 0.01, np.nan]], 0.0, r"\(p, 3\) array"),
    ([[0.01, 0.01, 0.005]], -1.0, "radius must be"),
    ([[0.01, 0.01, 0.005]], [0.1, 0.2], "radius must be"),
])
def test_malformed_input_gives_a_clear_error(mesh, points, radius, match):
    with pytest.raises(ValueError, match=match):
        EmbeddedPoints(mesh, points, radius=radius)


def test_the_old_private_module_re_exports_the_public_one():
    from softsim.actuators import embed_points
    from softsim.actuators import embedding as old
    from softsim import embedding as new
    assert old.EmbeddedPoints is new.EmbeddedPoints and embed_points is new.embed_points
    assert old.barycentric_coordinates is new.barycentric_coordinates


# ---------------------------------------------------------------- quadratic (10-node) meshes
def quadratic_field(rng):
    """A random quadratic displacement field u(X) (m) and the function evaluating it."""
    A, G, c = rng.standard_normal((3, 3, 3)) * 5.0, rng.standard_normal((3, 3)) * 0.1, rng.standard_normal(3) * 1e-3
    return lambda X: np.einsum("cij,pi,pj->pc", A, X, X) + X @ G.T + c  # noqa: E731


@pytest.fixture(scope="module")
def quadratic_mesh(mesh):
    from softsim.mesh import to_quadratic
    return to_quadratic(mesh)


def test_a_quadratic_field_is_reproduced_exactly_at_point_eyelets_on_a_quadratic_mesh(quadratic_mesh):
    P = interior_points()
    emb = EmbeddedPoints(quadratic_mesh, P)
    u = quadratic_field(np.random.default_rng(11))
    x = quadratic_mesh.vertices + u(quadratic_mesh.vertices)
    assert np.allclose(emb.positions(x), P + u(P), rtol=0, atol=1e-15)
    assert emb.shape_weights.shape == (len(P), 10) and np.allclose(emb.weights.sum(axis=1), 1.0)
    # mid-edge nodes take part (the weights are the quadratic shape functions, not the corners')
    assert (emb.vertices >= quadratic_mesh.n_vertices - len(quadratic_mesh.edges())).any()


def test_on_a_linear_mesh_a_quadratic_field_is_not_reproduced(mesh):
    """The check above can fail: linear weights miss the curvature of the field."""
    P = interior_points()
    u = quadratic_field(np.random.default_rng(11))
    emb = EmbeddedPoints(mesh, P)
    assert np.abs(emb.positions(mesh.vertices + u(mesh.vertices)) - (P + u(P))).max() > 1e-6


@pytest.mark.parametrize("radius", [0.0, 0.008])
def test_force_spreading_is_the_transpose_of_the_interpolation_and_exact_for_quadratic_fields(quadratic_mesh, radius):
    """The nodal forces Jᵀ f do the same virtual work on a quadratic displacement field as the
    point forces f on the field at the points -- for a ball eyelet, on the field's (tilted)
    kernel average over the ball (what an eyelet's tension spreads over the body)."""
    P = interior_points(4)
    emb = EmbeddedPoints(quadratic_mesh, P, radius=radius)
    rng = np.random.default_rng(12)
    f = rng.standard_normal((len(P), 3))
    nodal = (emb.jacobian().T @ f.ravel()).reshape(-1, 3)
    u = quadratic_field(rng)
    at_points = u(P) if radius == 0 else np.array([w @ u(X) for X, w in emb.samples])
    assert np.einsum("pc,pc->", nodal, u(quadratic_mesh.vertices)) == pytest.approx(np.einsum("pc,pc->", f, at_points), rel=1e-12)
    assert np.allclose(nodal.sum(axis=0), f.sum(axis=0))  # the total force is kept


@pytest.fixture(scope="module")
def curved_ball():
    """A coarse 10 mm ball (175 tets) made quadratic with its boundary snapped to a fine sphere."""
    import warnings

    import trimesh
    from softsim.mesh import tetrahedralize, to_quadratic
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        linear = tetrahedralize(trimesh.creation.icosphere(1, radius=0.01), target_tets=200, units="m")
    return linear, to_quadratic(linear, trimesh.creation.icosphere(5, radius=0.01))


def test_points_in_curved_elements_are_found_by_newton_on_the_curved_map(curved_ball):
    linear, curved = curved_ball
    rng = np.random.default_rng(5)
    d = rng.standard_normal((40, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    inner = d * 0.008 * rng.random((40, 1)) ** (1 / 3)
    # 0.1 mm under the sphere at snapped mid-edge nodes between two corners on the sphere: outside
    # the straight facets (the chord's midpoint is 0.5 mm further in), inside the curved tets
    faces = curved.boundary_faces_quadratic()
    on_sphere = np.isclose(np.linalg.norm(curved.vertices, axis=1), 0.01, rtol=1e-9)
    edge_nodes = [m for f in faces for (a, b), m in zip([(0, 1), (1, 2), (2, 0)], f[3:])
                  if on_sphere[f[a]] and on_sphere[f[b]]]
    mids = curved.vertices[np.unique(edge_nodes)[:20]]
    near = mids * (0.0099 / np.linalg.norm(mids, axis=1))[:, None]
    assert len(near) == 20
    with pytest.raises(PointOutsideMeshError, match=r"\(20 point\(s\) outside\)"):
        EmbeddedPoints(linear, near)
    P = np.vstack([near, inner])
    emb = EmbeddedPoints(curved, P)
    assert np.allclose(emb.positions(curved.vertices), P, rtol=0, atol=1e-15)
    assert (emb.barycentric >= 0).all() and np.allclose(emb.barycentric.sum(axis=1), 1.0)
    R, t = rotation([0.3, -1.0, 2.0], 1.1), np.array([0.004, 0.0, -0.02])
    assert np.allclose(emb.positions(curved.vertices @ R.T + t), P @ R.T + t, rtol=0, atol=1e-15)
    with pytest.raises(PointOutsideMeshError):
        EmbeddedPoints(curved, [[0.0, 0.0, 0.0102]])  # outside the curved ball too


# ---------------------------------------------------------------- ball eyelets (radius > 0)
# The kernel k = (1 - s²)², s = d / r. Cut by a plane at a distance h r from the centre (material
# on the centre's side), the ball keeps the kernel mass π/3 ∫_{-h}^{1} (1 - z²)³ dz (slices of
# radius √(1 - z²) hold π (1 - z²)³ / 3) of the whole 32π/105, with its centroid at
# ∫ z (1 - z²)³ dz / ∫ (1 - z²)³ dz (towards the material, in units of r).
from numpy.polynomial import polynomial as _poly  # noqa: E402

from softsim.embedding import EYELET_MODEL, ball_rule  # noqa: E402

_SLICE = _poly.polypow([1.0, 0.0, -1.0], 3)


def _slice_integral(coefficients, h):
    antiderivative = _poly.polyint(coefficients)
    return _poly.polyval(1.0, antiderivative) - _poly.polyval(-h, antiderivative)


def cut_ball_fraction(h):
    return _slice_integral(_SLICE, h) / (32 / 35)


def cut_ball_centroid(h):
    return _slice_integral(_poly.polymul([0.0, 1.0], _SLICE), h) / _slice_integral(_SLICE, h)


CUBE = 0.02       # a 20 mm cube
RADIUS = 0.004    # 4 mm balls
INNER = np.array([0.0101, 0.0097, 0.0103])   # the ball inside the body
CUT = np.array([0.0101, 0.0097, 0.002])      # 2 mm from the face z = 0: the ball is cut at h = 1/2


@pytest.fixture(scope="module")
def cubes():
    """The same 20 mm cube on three meshes (4³, 8³, 16³ cells: h = 5, 2.5, 1.25 mm; r = 4 mm)."""
    return {n: box_mesh(hi=(CUBE, CUBE, CUBE), divisions=(n, n, n)) for n in (4, 8, 16)}


def second_moment(emb, j):
    """Σ_a w_a (X_a - P)(X_a - P)ᵀ / r²: the footprint's second moment as the nodes see it."""
    Y = emb.mesh.vertices[emb.vertices] - emb.rest_points[j]
    return np.einsum("a,ai,aj->ij", emb.weights[j], Y, Y) / emb.radius[j] ** 2


def test_the_ball_rule_integrates_the_kernel_and_its_moments_exactly():
    samples, weights = ball_rule()
    assert len(samples) == 6 * 8 * 16 and np.all(np.linalg.norm(samples, axis=1) < 1) and np.all(weights > 0)
    assert weights.sum() == pytest.approx(32 * np.pi / 105, rel=1e-14)          # ∫ k over the unit ball
    assert np.abs(weights @ samples).max() < 1e-15                               # symmetric: no first moment
    assert np.allclose(np.einsum("q,qi,qj->ij", weights, samples, samples) / weights.sum(), np.eye(3) / 9, atol=1e-15)
    # a quartic: ∫ k x⁴ = ∫_0^1 (1 - s²)² s⁶ ds · ∫_{S²} n_x⁴ dΩ = (8/693)(4π/5)
    assert weights @ samples[:, 0] ** 4 == pytest.approx(8 / 693 * 4 * np.pi / 5, rel=1e-13)
    with pytest.raises(ValueError, match="radial and polar points"):
        ball_rule(0, 8)


def test_a_ball_eyelet_is_not_the_vertices_within_its_radius(cubes):
    """The footprint is the ball of material: on a mesh whose vertices are all farther than r from
    the point the ball still spreads the point over the several tets it overlaps."""
    mesh = cubes[4]  # 5 mm cells, r = 4 mm; the point 2.5 mm or more from every vertex
    P = np.array([[0.0075, 0.0075, 0.0075]])
    assert np.linalg.norm(mesh.vertices - P, axis=1).min() > RADIUS * 0.6
    emb = EmbeddedPoints(mesh, P, radius=RADIUS)
    assert len(emb.vertices) > 8  # the tets of more than one cell
    assert emb.kernel_fractions[0] == 1.0 and np.allclose(emb.kernel_centroids[0], P[0], atol=1e-18)


@pytest.mark.parametrize("order", [1, 2])
def test_affine_fields_are_reproduced_to_round_off_inside_and_across_the_boundary(cubes, order):
    from softsim.mesh import to_quadratic
    mesh = cubes[4] if order == 1 else to_quadratic(cubes[4])
    P = np.array([INNER, CUT, [0.0, 0.0, 0.0], [0.019, 0.001, 0.0195]])  # inside, cut, a corner, near an edge
    emb = EmbeddedPoints(mesh, P, radius=[RADIUS, RADIUS, 0.003, 0.002])
    rng = np.random.default_rng(3)
    G, c = rng.standard_normal((3, 3)) * 0.2, rng.standard_normal(3) * 1e-3
    x = mesh.vertices + mesh.vertices @ G.T + c
    assert np.abs(emb.positions(x) - (P + P @ G.T + c)).max() < 1e-17
    assert np.abs(emb.weights.sum(axis=1) - 1.0).max() < 1e-14
    assert emb.kernel_fractions[0] == 1.0 and emb.kernel_fractions[2] == pytest.approx(1 / 8, abs=1e-12)
    # the corner's kernel centroid lies inside the octant; the tilt moves the footprint back to P
    assert np.all(emb.kernel_centroids[2] > 0)


def test_a_ball_cut_by_the_surface_keeps_the_material_part_of_the_kernel(cubes):
    """Samples outside the body drop out: the kernel mass and centroid of B ∩ Ω against the closed
    form of a ball cut by a plane, on three meshes (the same on each: it is a property of the
    material), to the rule's accuracy for a kernel cut by a face (about 2 %)."""
    h = CUT[2] / RADIUS
    values = []
    for mesh in cubes.values():
        emb = EmbeddedPoints(mesh, [CUT], radius=RADIUS)
        values.append((emb.kernel_fractions[0], (emb.kernel_centroids[0, 2] - CUT[2]) / RADIUS))
        assert np.allclose(emb.kernel_centroids[0, :2], CUT[:2], atol=1e-18)
    values = np.array(values)
    assert np.ptp(values, axis=0).max() < 1e-12                        # mesh-independent
    assert values[0, 0] == pytest.approx(cut_ball_fraction(h), abs=0.025)  # 0.950 vs 0.929
    assert values[0, 1] == pytest.approx(cut_ball_centroid(h), abs=0.015)  # 0.034 r vs 0.047 r
    # a finer rule converges to the closed form
    fine = EmbeddedPoints(cubes[4], [CUT], radius=RADIUS, rule=ball_rule(12, 16))
    assert fine.kernel_fractions[0] == pytest.approx(cut_ball_fraction(h), abs=2e-3)


@pytest.mark.parametrize("point", [INNER, CUT], ids=["inside", "cut"])
def test_the_weights_converge_under_mesh_refinement(cubes, point):
    """Same ball, three meshes. Centroid: P on every mesh (to round-off). Second moment of the
    footprint: on quadratic meshes the ball's own (r²/9 per axis inside) on every mesh, to
    round-off; on linear meshes it converges to it at O(h²) (the interpolant of |X - P|² lies
    above it by O(h²)): within 20 % on the 1.25 mm mesh, the error falling 3x or more per halving."""
    from softsim.mesh import to_quadratic
    linear, quadratic = [], []
    for n, mesh in cubes.items():
        emb = EmbeddedPoints(mesh, [point], radius=RADIUS)
        assert np.abs(emb.weights[0] @ mesh.vertices[emb.vertices] - point).max() < 1e-17
        linear.append(second_moment(emb, 0))
        if n < 16:
            quadratic.append(second_moment(EmbeddedPoints(to_quadratic(mesh), [point], radius=RADIUS), 0))
    assert np.abs(quadratic[0] - quadratic[1]).max() < 1e-12
    if point is INNER:
        assert np.allclose(quadratic[0], np.eye(3) / 9, atol=1e-13)
    limit = quadratic[0]
    errors = [np.abs(m - limit).max() / np.abs(limit).max() for m in linear]
    assert errors[2] < 0.2 and errors[0] / errors[1] > 3 and errors[1] / errors[2] > 3, errors


def test_a_quadratic_field_on_a_quadratic_mesh_moves_the_point_by_its_ball_average(cubes):
    """On a quadratic mesh the point's displacement under a quadratic field u is the tilted kernel
    average of u itself (no interpolation error); inside the body that is u(P) + (r²/18) Δu."""
    from softsim.mesh import to_quadratic
    mesh = to_quadratic(cubes[4])
    P = np.array([INNER, CUT])
    emb = EmbeddedPoints(mesh, P, radius=RADIUS)
    A = np.random.default_rng(9).standard_normal((3, 3, 3)) * 5.0
    A = 0.5 * (A + A.transpose(0, 2, 1))

    def u(X):
        return np.einsum("cij,pi,pj->pc", A, X, X)

    moved = emb.positions(mesh.vertices + u(mesh.vertices)) - P
    laplacian = 2 * np.trace(A, axis1=1, axis2=2)
    assert np.abs(moved[0] - (u(P[:1])[0] + RADIUS ** 2 / 18 * laplacian)).max() < 1e-15
    X, w = emb.samples[1]
    assert np.abs(moved[1] - w @ u(X)).max() < 1e-15
    assert abs(moved[1] - u(P[1:])[0]).max() > 1e-8  # a ball does not follow the field's curvature at P


def test_the_weights_converge_with_the_ball_rule(cubes):
    """The default rule (6 x 8 x 16 samples) and a 12 x 16 x 32 one against a 24 x 32 x 64 one on
    the 5 mm mesh: the L1 distance of the weights (of a total weight 1) is below 1e-2 inside the
    body (measured 3.7e-3) and 3e-2 for the cut ball (1.3e-2), and falls 3x or more with the finer
    rule (the integrand has kinks at the element faces, so the rule converges algebraically)."""
    mesh = cubes[4]
    for point, tol in ((INNER, 1e-2), (CUT, 3e-2)):
        converged = EmbeddedPoints(mesh, [point], radius=RADIUS, rule=ball_rule(24, 32)).matrix().toarray()
        default = np.abs(EmbeddedPoints(mesh, [point], radius=RADIUS).matrix().toarray() - converged).sum()
        finer = np.abs(EmbeddedPoints(mesh, [point], radius=RADIUS, rule=ball_rule(12, 16)).matrix().toarray()
                       - converged).sum()
        assert default < tol and finer < default / 3, (default, finer)


def test_a_ball_with_almost_no_material_is_refused(cubes):
    mesh = cubes[4]
    corner = np.array([[0.0, 0.0, 0.0]])
    with pytest.raises(MeshError, match=r"marker 0 at \(0\.000, 0\.000, 0\.000\) mm: its 4 mm ball holds too little"):
        EmbeddedPoints(mesh, corner, radius=RADIUS, what="marker",
                       rule=(np.array([[-0.5, -0.5, -0.5], [0.5, -0.5, 0.1], [-0.1, 0.5, 0.2]]), np.ones(3)))
    assert isinstance(EYELET_MODEL, str) and "ball-average" in EYELET_MODEL
