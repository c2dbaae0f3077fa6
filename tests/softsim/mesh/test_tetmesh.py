"""TetMesh: volumes, boundary, BoxROI selection, quality report and validation."""
import numpy as np
import pytest

from softsim.errors import MeshError
from softsim.mesh import TetMesh, box_mesh, signed_volumes

REGULAR_TET = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)


def positive_regular_tet():
    return TetMesh.from_arrays(REGULAR_TET, [[0, 1, 2, 3]], fix_orientation=True)


def test_box_volume_and_positive_tets():
    mesh = box_mesh((0, 0, 0), (0.3, 0.2, 0.1), (3, 2, 4))
    assert mesh.n_tets == 6 * 3 * 2 * 4
    assert np.all(mesh.volumes() > 0)
    assert mesh.total_volume() == pytest.approx(0.3 * 0.2 * 0.1, rel=1e-12)


def test_boundary_faces_are_outward_and_close_the_volume():
    mesh = box_mesh((0, 0, 0), (0.3, 0.2, 0.1), (3, 2, 2))
    faces = mesh.boundary_faces()
    x = mesh.vertices[faces]
    # Divergence theorem: V = 1/3 * sum(centroid . area-vector) only for an outward closed surface.
    area_vectors = 0.5 * np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
    assert np.einsum("ij,ij->", x.mean(axis=1), area_vectors) / 3 == pytest.approx(mesh.total_volume(), rel=1e-12)
    # Structured box: 2 triangles per boundary cell face.
    assert len(faces) == 2 * 2 * (3 * 2 + 3 * 2 + 2 * 2)
    lo, hi = mesh.bounding_box()
    on_box = np.any(np.isclose(mesh.vertices, lo) | np.isclose(mesh.vertices, hi), axis=1)
    assert set(mesh.boundary_vertices()) == set(np.flatnonzero(on_box))


def test_select_box_matches_brute_force_inclusive():
    rng = np.random.default_rng(3)
    mesh = box_mesh((0, 0, 0), (1, 1, 1), (4, 4, 4))
    for _ in range(20):
        lo = rng.uniform(-0.2, 0.8, 3).round(2)
        hi = lo + rng.uniform(0.0, 0.6, 3).round(2)
        expected = [i for i, p in enumerate(mesh.vertices) if all(lo[k] <= p[k] <= hi[k] for k in range(3))]
        assert mesh.select_box(lo, hi).tolist() == expected
    # Inclusive bounds: a box whose faces lie exactly on a vertex plane includes that plane.
    assert len(mesh.select_box((0, 0, 0), (0.25, 1, 1))) == 2 * 5 * 5


def test_quality_of_a_regular_tet():
    q = positive_regular_tet().quality()
    assert q.min_dihedral_deg == pytest.approx(np.degrees(np.arccos(1 / 3)), abs=1e-9)
    assert q.max_dihedral_deg == pytest.approx(q.min_dihedral_deg, abs=1e-9)
    assert q.n_inverted == 0 and q.n_degenerate == 0
    assert q.max_aspect_ratio == pytest.approx(np.sqrt(3 / 2), rel=1e-9)  # edge / altitude
    assert "dihedral angle" in q.summary()


def test_quality_detects_a_flat_sliver():
    sliver = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 0.5, 1e-3]])
    q = TetMesh.from_arrays(sliver, [[0, 1, 2, 3]], fix_orientation=True).quality()
    assert q.max_dihedral_deg > 170 and q.max_aspect_ratio > 100


def test_inverted_tets_raise_unless_fixed():
    flipped = [[0, 2, 1, 3]] if signed_volumes(REGULAR_TET, np.array([[0, 1, 2, 3]]))[0] > 0 else [[0, 1, 2, 3]]
    with pytest.raises(MeshError, match="inverted"):
        TetMesh(REGULAR_TET, flipped)
    fixed = TetMesh.from_arrays(REGULAR_TET, flipped, fix_orientation=True)
    assert fixed.volumes()[0] > 0


@pytest.mark.parametrize("vertices, tets, message", [
    (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float), [[0, 1, 2, 3]], "zero-volume"),
    (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.nan]]), [[0, 1, 2, 3]], "NaN"),
    (REGULAR_TET, [[0, 1, 2, 4]], "out of range"),
    (REGULAR_TET, np.zeros((0, 4), int), "no tetrahedra"),
    (REGULAR_TET[:, :2], [[0, 1, 2, 3]], "shape"),
])
def test_invalid_arrays_raise_mesh_error(vertices, tets, message):
    with pytest.raises(MeshError, match=message):
        TetMesh.from_arrays(vertices, tets, fix_orientation=True)


def test_drop_unused_vertices_keeps_geometry():
    vertices = np.vstack([REGULAR_TET, [[9.0, 9.0, 9.0]]])
    mesh = TetMesh.from_arrays(vertices, [[0, 1, 2, 3]], fix_orientation=True, drop_unused=True)
    assert mesh.n_vertices == 4
    assert mesh.total_volume() == pytest.approx(positive_regular_tet().total_volume())


def test_regions_default_to_zero_and_are_validated():
    mesh = box_mesh(divisions=(1, 1, 1))
    assert mesh.regions.tolist() == [0] * 6
    with pytest.raises(MeshError, match="regions"):
        TetMesh(mesh.vertices, mesh.tets, np.zeros(5))
