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
