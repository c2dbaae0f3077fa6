"""Cavity surfaces: the enclosed volume of a cavity's wall (sealed, or open and closed by a fan)
and its exact first and second derivatives, matched user surfaces, bad input.

Volumes are checked against the exact polyhedral volume, derivatives against central finite
differences (relative 1e-6), the Hessian's sparsity against the per-face form (never a dense
block over the cavity's dofs)."""
import warnings

import numpy as np
import pytest
import trimesh

from softsim.actuators import CavitySurface
from softsim.errors import MeshError
from softsim.mesh import TetMesh, box_mesh, tetrahedralize

RTOL = 1e-6


def hollow_cube(cells=3, size=0.03):
    """A cube of ``cells``³ cells (odd) whose centre cell is a sealed void; returns (mesh, lo, hi)
    of the void."""
    cube = box_mesh(hi=(size,) * 3, divisions=(cells,) * 3)
    h = size / cells
    centre = cube.vertices[cube.tets].mean(axis=1)
    keep = np.any(np.abs(centre - size / 2) > h / 2, axis=1)
    lo, hi = np.full(3, size / 2 - h / 2), np.full(3, size / 2 + h / 2)
    return TetMesh.from_arrays(cube.vertices, cube.tets[keep]), lo, hi


def pocket_block():
    """A 30 × 30 × 20 mm block with a 10 mm pocket open at the top (z = 20 mm)."""
    block = box_mesh(hi=(0.03, 0.03, 0.02), divisions=(3, 3, 2))
    c = block.vertices[block.tets].mean(axis=1)
    pocket = (np.abs(c[:, 0] - 0.015) < 0.005) & (np.abs(c[:, 1] - 0.015) < 0.005) & (c[:, 2] > 0.01)
    mesh = TetMesh.from_arrays(block.vertices, block.tets[~pocket], drop_unused=True)
    return mesh, (0.0099, 0.0099, 0.0099), (0.0201, 0.0201, 0.0201)


def perturbed(mesh, amplitude=1e-3, seed=0):
    return mesh.vertices + amplitude * np.random.default_rng(seed).standard_normal(mesh.vertices.shape)


def dense(n, dofs, values):
    g = np.zeros(n)
    g[dofs] = values
    return g


def fd_gradient(surface, x, h=1e-7):
    g = np.zeros(x.size)
    for k in surface.dofs:
        e = np.zeros(x.size)
        e[k] = h
        g[k] = (surface.volume(x + e.reshape(x.shape)) - surface.volume(x - e.reshape(x.shape))) / (2 * h)
    return g


def fd_hessian(surface, x, h=1e-7):
    H = np.zeros((x.size, x.size))
    for k in surface.dofs:
        e = np.zeros(x.size)
        e[k] = h
        H[:, k] = (dense(x.size, *surface.gradient(x + e.reshape(x.shape)))
                   - dense(x.size, *surface.gradient(x - e.reshape(x.shape)))) / (2 * h)
    return 0.5 * (H + H.T)


def assert_derivatives_exact(surface, x):
    g = dense(x.size, *surface.gradient(x))
    err_g = np.linalg.norm(fd_gradient(surface, x) - g) / np.linalg.norm(g)
    assert err_g <= RTOL, f"gradient vs FD: {err_g:.2e}"
    H = surface.hessian_matrix(x).toarray()
    H_fd = fd_hessian(surface, x)
    err_h = np.abs(H_fd - H).max() / np.abs(H).max()
    assert err_h <= RTOL, f"Hessian vs FD: {err_h:.2e}"
    inside = np.zeros(H.shape, bool)
    inside[surface.pattern_rows, surface.pattern_cols] = inside[surface.pattern_cols, surface.pattern_rows] = True
    assert np.abs(H_fd[~inside]).max(initial=0.0) <= RTOL * np.abs(H_fd).max(), "Hessian non-zeros outside the pattern"


# ---------------------------------------------------------------------------- sealed cavities
def test_a_sealed_void_encloses_its_exact_volume_with_exact_derivatives():
    mesh, lo, hi = hollow_cube()
    surface = CavitySurface.from_box(mesh, lo - 1e-6, hi + 1e-6)
    assert surface.holes == []
    assert surface.rest_volume == pytest.approx(0.01 ** 3, rel=1e-12)
    assert surface.rest_area == pytest.approx(6 * 0.01 ** 2, rel=1e-12)
    assert_derivatives_exact(surface, perturbed(mesh))


def test_the_volume_of_a_closed_surface_is_invariant_under_rigid_motions():
    mesh, lo, hi = hollow_cube()
    surface = CavitySurface.from_box(mesh, lo - 1e-6, hi + 1e-6)
    x = perturbed(mesh)
    theta = 0.7
    R = np.array([[np.cos(theta), -np.sin(theta), 0], [np.sin(theta), np.cos(theta), 0], [0, 0, 1]])
    moved = x @ R.T + [0.3, -0.2, 1.5]
    assert surface.volume(moved) == pytest.approx(surface.volume(x), rel=1e-12)
    # the pressure forces of a closed cavity are self-equilibrated: no net force, no net moment
    g = dense(x.size, *surface.gradient(x)).reshape(-1, 3)
    assert np.abs(g.sum(axis=0)).max() <= 1e-12 * np.abs(g).max()
    assert np.abs(np.cross(x, g).sum(axis=0)).max() <= 1e-12 * np.abs(g).max() * np.abs(x).max()


def test_the_gradient_is_a_third_of_the_area_vectors_around_each_vertex():
    """For a closed surface ∂V/∂x_a = −Σ_{f ∋ a} A_f n_f / 3 (A_f n_f the area vector of the wall
    triangle f, pointing into the cavity): a uniform pressure, a third of each face on each corner."""
    mesh, lo, hi = hollow_cube()
    surface = CavitySurface.from_box(mesh, lo - 1e-6, hi + 1e-6)
    x = perturbed(mesh)
    p = x[surface.triangles]
    area_vectors = 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    expected = np.zeros((mesh.n_vertices, 3))
    for corner in range(3):
        np.add.at(expected, surface.triangles[:, corner], -area_vectors / 3)
    assert np.allclose(dense(x.size, *surface.gradient(x)).reshape(-1, 3), expected, rtol=0, atol=1e-15)


def test_a_tetgen_cavity_from_its_labelled_surface():
    outer = trimesh.creation.box((30.0, 30.0, 30.0))
    void = trimesh.creation.icosphere(1, radius=8.0)
    void.invert()
    mesh = tetrahedralize(trimesh.util.concatenate([outer, void]), max_volume=40.0, units="mm")
    surface = CavitySurface.from_mesh(mesh, "cavity_0")
    assert surface.holes == []
    assert surface.rest_volume == pytest.approx(mesh.surface_enclosed_volume("cavity_0"), rel=1e-12)
    assert surface.rest_volume == pytest.approx(void.volume * -1e-9, rel=1e-9)
    assert_derivatives_exact(surface, perturbed(mesh, 2e-4))


def test_the_hessian_is_sparse_per_face_never_a_dense_cavity_block():
    """80 wall triangles on 42 vertices: at most 9 × 9 entries per triangle (upper half), far
    fewer than the (3 · 42)² of a dense block, and O(faces) as the wall is refined."""
    counts = {}
    for subdivisions in (1, 2):
        outer = trimesh.creation.box((30.0, 30.0, 30.0))
        void = trimesh.creation.icosphere(subdivisions, radius=8.0)
        void.invert()
        mesh = tetrahedralize(trimesh.util.concatenate([outer, void]), max_volume=200.0, units="mm")
        surface = CavitySurface.from_mesh(mesh, "cavity_0")
        k = len(surface.vertices)
        nnz = len(surface.pattern_rows)
        assert nnz <= 0.5 * 81 * len(surface.triangles) + 3 * k
        assert nnz < 0.25 * (3 * k) ** 2 or subdivisions == 1
        counts[subdivisions] = (k, nnz)
    (k1, n1), (k2, n2) = counts[1], counts[2]
    assert n2 / n1 == pytest.approx(k2 / k1, rel=0.25)     # linear in the wall's size


def test_a_projected_hessian_is_positive_semidefinite():
    mesh, lo, hi = hollow_cube()
    surface = CavitySurface.from_box(mesh, lo - 1e-6, hi + 1e-6)
    x = perturbed(mesh)
    for scale in (-5e3, 5e3):
        H = surface.hessian_matrix(x, scale, project=True).toarray()
        assert np.linalg.eigvalsh(H).min() >= -1e-12 * np.abs(H).max()
        assert np.linalg.eigvalsh(surface.hessian_matrix(x, scale).toarray()).min() < 0   # exact: indefinite


# ---------------------------------------------------------------------------- open cavities
@pytest.mark.parametrize("centre", ["rim_mean", (0.015, 0.015, 0.02), (0.012, 0.017, 0.026)],
                         ids=["moving centre", "fixed centre on the lid", "fixed centre above"])
def test_an_open_pocket_is_closed_by_a_fan_with_exact_derivatives(centre):
    mesh, lo, hi = pocket_block()
    surface = CavitySurface.from_box(mesh, lo, hi, hole_centres=centre)
    assert len(surface.holes) == 1 and len(surface.holes[0]) >= 4
    assert np.allclose(mesh.vertices[surface.holes[0], 2], 0.02)            # the rim is the pocket's mouth
    cone = 0.0 if isinstance(centre, str) else 0.01 ** 2 * (centre[2] - 0.02) / 3   # lid above: a pyramid
    assert surface.rest_volume == pytest.approx(0.01 ** 3 + cone, rel=1e-12)
    assert_derivatives_exact(surface, perturbed(mesh))


def test_a_moving_lid_follows_the_rim_and_a_fixed_one_does_not():
    mesh, lo, hi = pocket_block()
    moving = CavitySurface.from_box(mesh, lo, hi)
    fixed = CavitySurface.from_box(mesh, lo, hi, hole_centres=(0.015, 0.015, 0.02))
    lifted = mesh.vertices + [0.0, 0.0, 0.004]           # the whole block moves up 4 mm
    assert moving.volume(lifted) == pytest.approx(moving.rest_volume, rel=1e-12)
    # the fixed centre is now 4 mm below the mouth: the lid is a pyramid into the pocket
    assert fixed.volume(lifted) == pytest.approx(fixed.rest_volume - 0.01 ** 2 * 0.004 / 3, rel=1e-12)


# ---------------------------------------------------------------------------- user surfaces
def test_a_user_surface_is_matched_to_the_mesh_boundary_whatever_its_winding():
    mesh, lo, hi = hollow_cube()
    reference = CavitySurface.from_box(mesh, lo - 1e-6, hi + 1e-6)
    verts_mm = mesh.vertices[reference.triangles].reshape(-1, 3) * 1e3
    faces = np.arange(len(verts_mm)).reshape(-1, 3)
    for winding in (faces, faces[:, ::-1]):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # (the inside-out one warns: next test)
            surface = CavitySurface.from_surface(mesh, (verts_mm, winding), units="mm")
        assert surface.rest_volume == pytest.approx(reference.rest_volume, rel=1e-12)


def test_an_inside_out_surface_is_repaired_with_a_one_line_warning_naming_the_cavity():
    mesh, lo, hi = hollow_cube()
    reference = CavitySurface.from_box(mesh, lo - 1e-6, hi + 1e-6)
    verts_mm = mesh.vertices[reference.triangles].reshape(-1, 3) * 1e3
    faces = np.arange(len(verts_mm)).reshape(-1, 3)
    n = len(faces)
    with pytest.warns(UserWarning) as record:
        CavitySurface.from_surface(mesh, (verts_mm, faces[:, ::-1]), units="mm", name="chamber")
    (message,) = [str(w.message) for w in record]
    assert "\n" not in message and message.startswith("chamber: ")
    assert f"is inside-out: all its {n} triangles point into the solid; repaired" in message
    partly = faces.copy()
    partly[:2] = partly[:2, ::-1]
    with pytest.warns(UserWarning, match=rf"chamber: the cavity surface has 2 of its {n} triangles pointing into"):
        CavitySurface.from_surface(mesh, (verts_mm, partly), units="mm", name="chamber")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the mesh's own orientation, in any cyclic order: no word
        CavitySurface.from_surface(mesh, (verts_mm, np.roll(faces, 1, axis=1)), units="mm", name="chamber")


def test_a_user_stl_file_of_the_cavity(tmp_path):
    mesh, lo, hi = hollow_cube()
    reference = CavitySurface.from_box(mesh, lo - 1e-6, hi + 1e-6)
    stl = tmp_path / "void.stl"
    trimesh.Trimesh(mesh.vertices * 1e3, reference.triangles).export(stl)
    assert CavitySurface.from_surface(mesh, stl).rest_volume == pytest.approx(1e-6, rel=1e-9)


def test_a_user_surface_off_the_mesh_names_the_vertices_that_do_not_match():
    mesh, lo, hi = hollow_cube()
    shifted = trimesh.creation.box((10.0, 10.0, 10.0)).apply_translation((15.0, 15.0, 15.3))
    with pytest.raises(MeshError, match=r"surface vertices match no mesh vertex.*vertex 0 at"):
        CavitySurface.from_surface(mesh, shifted, units="mm")


def test_a_face_that_is_not_on_the_boundary_is_named():
    mesh, lo, hi = hollow_cube()
    faces = np.sort(mesh.tets[:, [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]].reshape(-1, 3), axis=1)
    unique, counts = np.unique(faces, axis=0, return_counts=True)
    inner = unique[counts == 2][:1]                      # a face shared by two tets: inside the solid
    with pytest.raises(MeshError, match=r"1 of 1 faces are not boundary faces of the mesh: face 0 \(centroid"):
        CavitySurface.from_faces(mesh, inner)


# ---------------------------------------------------------------------------- bad input
def test_bad_surfaces_are_refused_with_the_reason():
    mesh, lo, hi = hollow_cube()
    good = CavitySurface.from_box(mesh, lo - 1e-6, hi + 1e-6).triangles
    flipped = good.copy()
    flipped[0] = flipped[0, ::-1]
    with pytest.raises(MeshError, match="not consistently oriented"):
        CavitySurface(mesh.vertices, flipped)
    with pytest.raises(MeshError, match="lie in"):
        CavitySurface(mesh.vertices, good + mesh.n_vertices)
    with pytest.raises(MeshError, match="repeats a vertex"):
        CavitySurface(mesh.vertices, [[0, 0, 1]])
    with pytest.raises(MeshError, match=r"\(f, 3\) triangles"):
        CavitySurface(mesh.vertices, np.zeros((0, 3), int))
    with pytest.raises(MeshError, match="no surface named 'cavity_0'"):
        CavitySurface.from_mesh(mesh, "cavity_0")
    with pytest.raises(MeshError, match="no boundary triangle"):
        CavitySurface.from_box(mesh, (1, 1, 1), (2, 2, 2))
    pocket, plo, phi = pocket_block()
    with pytest.raises(MeshError, match="2 hole centres given for 1 holes"):
        CavitySurface.from_box(pocket, plo, phi, hole_centres=["rim_mean", "rim_mean"])
    with pytest.raises(MeshError, match="finite"):
        CavitySurface.from_box(pocket, plo, phi, hole_centres=(np.nan, 0.0, 0.0))


def test_a_large_hole_is_expanded_once_its_rim_block_is_the_only_dense_part():
    """A hemisphere wall with a 160-node rim closed by a moving centre: the rim's vertices are
    coupled with each other (one (3R)² block), the rest stays per face — the fan's 160 triangles
    do not each expand the rim again (that would be R³ entries)."""
    from scipy.spatial import ConvexHull
    R = 160
    theta = 2 * np.pi * np.arange(R) / R
    rim = np.column_stack([np.cos(theta), np.sin(theta), np.zeros(R)])
    k = np.arange(600) + 0.5
    z = k / 600 * 0.98
    phi = np.pi * (1 + 5 ** 0.5) * k
    cap = np.column_stack([np.sqrt(1 - z ** 2) * np.cos(phi), np.sqrt(1 - z ** 2) * np.sin(phi), z])
    points = 0.01 * np.vstack([rim, cap, [[0.0, 0.0, -1.0]]])                # a pole below closes the hull
    hull = ConvexHull(points).simplices
    tris = hull[~np.any(hull == len(points) - 1, axis=1)]                    # drop the pole's fan: open
    tris = tris[np.all(points[tris, 2] >= 0, axis=1)]
    centres = points[tris].mean(axis=1)
    outward = np.einsum("ij,ij->i", np.cross(points[tris[:, 1]] - points[tris[:, 0]], points[tris[:, 2]] - points[tris[:, 0]]),
                        centres) > 0
    tris[outward] = tris[outward][:, ::-1]
    surface = CavitySurface(points, tris)
    assert len(surface.holes) == 1 and len(surface.holes[0]) == R
    assert surface.rest_volume == pytest.approx(2 / 3 * np.pi * 1e-6, rel=0.01)
    nnz = len(surface.pattern_rows)
    assert nnz <= 0.5 * (3 * R) ** 2 + 1.5 * R + 0.5 * 81 * len(tris)
    x = points * 1.01
    H = surface.hessian_matrix(x).toarray()
    g = lambda y: dense(y.size, *surface.gradient(y))
    e = np.zeros(x.size)
    e[3 * surface.holes[0][0]] = 1e-7                                         # one column through the rim
    column = (g(x + e.reshape(x.shape)) - g(x - e.reshape(x.shape))) / 2e-7
    assert np.abs(column - H[:, 3 * surface.holes[0][0]]).max() <= RTOL * np.abs(H).max()
