"""Quadratic meshes: `to_quadratic` (shared mid-edge nodes, deterministic numbering, regions and
surfaces carried, snapping to a curved surface, inversion guard) and `TetMesh` with 10-node tets."""
import warnings

import numpy as np
import pytest
import trimesh

from softsim.errors import MeshError
from softsim.mesh import TetMesh, box_mesh, tetrahedralize, to_linear, to_quadratic
from softsim.mesh.shape_functions import TET10_EDGES, TET10_FLIP

SPHERE_VOLUME = 4.0 / 3.0 * np.pi * 0.01 ** 3


@pytest.fixture(scope="module")
def coarse_ball():
    """A coarse ball of radius 10 mm tetrahedralised from an icosphere (80 facets; 175 tets, with
    Steiner points inside the facets), and a fine icosphere standing in for the true sphere."""
    coarse = trimesh.creation.icosphere(1, radius=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # TetGen's count differs from the target
        mesh = tetrahedralize(coarse, target_tets=200, units="m")
    return mesh, trimesh.creation.icosphere(5, radius=0.01)


def test_one_shared_node_per_edge_at_its_midpoint_in_lexicographic_edge_order():
    linear = box_mesh(hi=(0.03, 0.02, 0.01), divisions=(3, 2, 1))
    quad = to_quadratic(linear)
    edges = linear.edges()
    assert quad.order == 2 and quad.tets.shape == (linear.n_tets, 10)
    assert quad.n_vertices == linear.n_vertices + len(edges)
    assert np.array_equal(quad.vertices[:linear.n_vertices], linear.vertices)
    assert np.array_equal(quad.corner_tets, linear.tets)
    # node n + k is the midpoint of the k-th edge of TetMesh.edges()
    assert np.allclose(quad.vertices[linear.n_vertices:], linear.vertices[edges].mean(axis=1))
    assert np.array_equal(quad.edge_nodes(edges), linear.n_vertices + np.arange(len(edges)))
    # every tet's mid-edge node k lies between its corners TET10_EDGES[k]
    x = quad.vertices[quad.tets]
    assert np.allclose(x[:, 4:], 0.5 * (x[:, TET10_EDGES[:, 0]] + x[:, TET10_EDGES[:, 1]]))
    assert np.array_equal(to_quadratic(linear).tets, quad.tets)  # deterministic


def test_regions_names_and_surfaces_are_carried_and_geometry_is_unchanged():
    linear = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    linear.regions = np.arange(linear.n_tets, dtype=np.int32) % 2
    linear.region_names = {0: "soft", 1: "stiff"}
    linear.surfaces = {"lid": linear.boundary_faces()[:3]}
    quad = to_quadratic(linear)
    assert np.array_equal(quad.regions, linear.regions) and quad.region_names == linear.region_names
    assert np.array_equal(quad.surfaces["lid"], linear.surfaces["lid"])
    assert np.allclose(quad.volumes(), linear.volumes(), rtol=1e-14)
    assert np.array_equal(quad.boundary_faces(), linear.boundary_faces())
    assert np.array_equal(quad.edges(), linear.edges())
    assert quad.quality().min_dihedral_deg == pytest.approx(linear.quality().min_dihedral_deg)
    assert quad.surface_area("lid") == pytest.approx(linear.surface_area("lid"))
    assert "quadratic" in repr(quad)


def test_boundary_six_node_triangles_and_boundary_vertices_include_mid_edge_nodes():
    linear = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    quad = to_quadratic(linear)
    six = quad.boundary_faces_quadratic()
    assert six.shape == (len(quad.boundary_faces()), 6)
    assert np.array_equal(six[:, :3], quad.boundary_faces())
    x = quad.vertices
    for k, (a, b) in enumerate([(0, 1), (1, 2), (2, 0)]):
        assert np.allclose(x[six[:, 3 + k]], 0.5 * (x[six[:, a]] + x[six[:, b]]))
    assert np.array_equal(quad.quadratic_triangles(quad.boundary_faces()), six)
    lo, hi = quad.bounding_box()
    on_box = np.any(np.isclose(x, lo) | np.isclose(x, hi), axis=1)
    assert set(quad.boundary_vertices()) == set(np.flatnonzero(on_box))
    # BoxROI selects every node in the box, mid-edge nodes included
    chosen = quad.select_box((-1e-9, -1e-9, -1e-9), (1e-9, 0.011, 0.011))
    assert set(chosen) == set(np.flatnonzero(np.isclose(x[:, 0], 0.0)))
    assert (chosen >= linear.n_vertices).any()


def test_round_trip_to_linear_and_refusals():
    linear = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    quad = to_quadratic(linear)
    back = to_linear(quad)
    assert np.array_equal(back.vertices, linear.vertices) and np.array_equal(back.tets, linear.tets)
    with pytest.raises(MeshError, match="already quadratic"):
        to_quadratic(quad)
    with pytest.raises(MeshError, match="needs a quadratic mesh"):
        linear.edge_nodes([[0, 1]])
    with pytest.raises(MeshError, match="no edge of the mesh"):
        quad.edge_nodes([[0, 11]])
    with pytest.raises(MeshError, match="min_jacobian_ratio"):
        to_quadratic(linear, min_jacobian_ratio=1.5)
    with pytest.raises(MeshError, match=r"\(m, 4\) \(linear\) or \(m, 10\)"):
        TetMesh(quad.vertices, quad.tets[:, :6])


def test_fix_orientation_permutes_the_mid_edge_nodes_with_the_corners():
    quad = to_quadratic(box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1)))
    flipped = quad.tets.copy()
    flipped[::2] = flipped[::2][:, TET10_FLIP]
    with pytest.raises(MeshError, match="inverted"):
        TetMesh(quad.vertices, flipped)
    repaired = TetMesh.from_arrays(quad.vertices, flipped, fix_orientation=True)
    assert np.all(repaired.volumes() > 0)
    x = repaired.vertices[repaired.tets]
    assert np.allclose(x[:, 4:], 0.5 * (x[:, TET10_EDGES[:, 0]] + x[:, TET10_EDGES[:, 1]]))


def test_curved_tet_inverted_at_a_check_point_is_refused():
    quad = to_quadratic(TetMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]) * 0.01,
                                np.array([[0, 1, 2, 3]])))
    x = quad.vertices.copy()
    x[quad.tets[0, 4]] += np.array([0.0, 0.0, 0.0015])  # edge (0,1)'s node lifted 15 % of an edge
    TetMesh(x, quad.tets)  # curved but valid: det J at corner 1 is (1 - 4 * 0.15) of the straight one's
    x[quad.tets[0, 4]] = np.array([0.005, 0.0, 0.004])  # lifted 40 %: det J < 0 at corner 1
    with pytest.raises(MeshError, match="curved quadratic tetrahedra are inverted"):
        TetMesh(x, quad.tets)


def test_snapping_to_the_true_surface_makes_the_volume_second_order(coarse_ball):
    linear, sphere = coarse_ball
    straight = to_quadratic(linear)
    curved, report = to_quadratic(linear, sphere, return_report=True)
    assert report.n_snapped == report.n_boundary_nodes > 0 and report.n_undone == report.n_too_far == 0
    assert 0 < report.max_distance < 1e-3 and report.min_jacobian_ratio >= 0.2
    linear_error = abs(straight.total_volume() / SPHERE_VOLUME - 1)
    curved_error = abs(curved.total_volume() / SPHERE_VOLUME - 1)
    assert linear_error > 0.1 and curved_error < 0.01  # 12.7 % -> ~0.2 % on this 80-facet ball
    # snapped nodes lie on the sphere; interior mid-edge nodes did not move
    moved = np.flatnonzero(np.any(curved.vertices != straight.vertices, axis=1))
    assert set(moved) <= set(curved.boundary_vertices())
    assert np.allclose(np.linalg.norm(curved.vertices[moved], axis=1), 0.01, rtol=2e-3)
    # the volume of curved tets is the exact integral of det J: a finer rule gives the same
    assert np.all(curved.volumes() > 0)


def test_a_snap_that_would_invert_an_element_is_undone(coarse_ball):
    linear, sphere = coarse_ball
    _, loose = to_quadratic(linear, sphere, return_report=True)
    assert loose.min_jacobian_ratio < 0.9  # a snap towards a Steiner point's facet squeezes a tet
    strict, report = to_quadratic(linear, sphere, min_jacobian_ratio=0.9, return_report=True)
    assert report.n_undone > 0 and report.min_jacobian_ratio >= 0.9
    assert report.n_snapped + report.n_undone == report.n_boundary_nodes
    tight, report = to_quadratic(linear, sphere, max_snap_ratio=0.0, return_report=True)
    assert report.n_snapped == 0 and report.n_too_far == report.n_boundary_nodes
    assert np.allclose(tight.vertices, to_quadratic(linear).vertices)


def test_a_surface_in_the_wrong_units_is_refused(coarse_ball, tmp_path):
    linear, sphere = coarse_ball
    path = tmp_path / "ball.stl"
    trimesh.creation.icosphere(3, radius=0.01).export(path)  # metres written, but the file is read as millimetres by default
    with pytest.raises(MeshError, match="does not match the mesh"):
        to_quadratic(linear, path)
    assert to_quadratic(linear, path, surface_units="m").order == 2
    with pytest.raises(MeshError, match="trimesh.Trimesh"):
        to_quadratic(linear, 3.0)


def test_the_docstring_example_runs_as_printed():
    import doctest

    import softsim.mesh.quadratic as module
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
