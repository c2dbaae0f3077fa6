"""EmbeddedPoints: points embedded in the rest mesh follow the body -- linear displacement fields
exactly at the points (barycentric weights are exact for linear fields), rigid motions exactly
also when spread over a radius, the sparse map agrees with positions(), and a point outside
the mesh is refused with its position named."""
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


@pytest.mark.parametrize("radius", [0.0, 0.008])
def test_a_quadratic_field_is_reproduced_exactly_on_a_quadratic_mesh(quadratic_mesh, radius):
    P = interior_points()
    emb = EmbeddedPoints(quadratic_mesh, P, radius=radius)
    u = quadratic_field(np.random.default_rng(11))
    x = quadratic_mesh.vertices + u(quadratic_mesh.vertices)
    assert np.allclose(emb.positions(x), P + u(P), rtol=0, atol=1e-15)
    assert emb.shape_weights.shape == (len(P), 10) and np.allclose(emb.weights.sum(axis=1), 1.0)
    # mid-edge nodes take part (the weights are the quadratic shape functions, not the corners')
    assert (emb.vertices >= quadratic_mesh.n_vertices - len(quadratic_mesh.edges())).any()
    if radius:
        assert len(emb.vertices) > len(np.unique(quadratic_mesh.tets[emb.tets]))


def test_on_a_linear_mesh_a_quadratic_field_is_not_reproduced(mesh):
    """The check above can fail: linear weights miss the curvature of the field."""
    P = interior_points()
    u = quadratic_field(np.random.default_rng(11))
    emb = EmbeddedPoints(mesh, P)
    assert np.abs(emb.positions(mesh.vertices + u(mesh.vertices)) - (P + u(P))).max() > 1e-6


@pytest.mark.parametrize("radius", [0.0, 0.008])
def test_force_spreading_is_the_transpose_of_the_interpolation_and_exact_for_quadratic_fields(quadratic_mesh, radius):
    """The nodal forces Jᵀ f do the same virtual work on a quadratic displacement field as the
    point forces f on the field at the points (what an eyelet's tension spreads over the body)."""
    P = interior_points(4)
    emb = EmbeddedPoints(quadratic_mesh, P, radius=radius)
    rng = np.random.default_rng(12)
    f = rng.standard_normal((len(P), 3))
    nodal = (emb.jacobian().T @ f.ravel()).reshape(-1, 3)
    u = quadratic_field(rng)
    assert np.einsum("pc,pc->", nodal, u(quadratic_mesh.vertices)) == pytest.approx(np.einsum("pc,pc->", f, u(P)), rel=1e-12)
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
