"""Pictures of quadratic meshes: each 6-node boundary triangle is drawn as 4 flat triangles through
its corner and mid-edge nodes (outward, covering the face), so a bent or curved surface shows its
curvature; per-face values colour all 4, per-vertex values use the mid-edge nodes too."""
import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from softsim.mesh import to_quadratic
from softsim.viz import render_gait_animation, render_surface
from softsim.viz.animation import frame_face_values
from softsim.viz.surface import display_faces


@pytest.fixture
def quadratic_slab(slab):
    return to_quadratic(slab)


def area_vectors(points, tris):
    x = points[tris]
    return 0.5 * np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])


def test_four_outward_triangles_per_face_tile_it(quadratic_slab):
    mesh = quadratic_slab
    tris, parent = display_faces(mesh)
    faces = mesh.boundary_faces()
    assert tris.shape == (4 * len(faces), 3) and np.array_equal(np.bincount(parent), np.full(len(faces), 4))
    # every sub-triangle has its face's orientation, and the 4 add up to the face (a straight mesh)
    sub, whole = area_vectors(mesh.vertices, tris), area_vectors(mesh.vertices, faces)
    summed = np.zeros_like(whole)
    np.add.at(summed, parent, sub)
    assert np.allclose(summed, whole, rtol=0, atol=1e-18)
    assert np.all(np.einsum("ij,ij->i", sub, whole[parent]) > 0)
    assert set(np.unique(tris)) == set(mesh.boundary_vertices())  # mid-edge nodes drawn


def test_a_linear_mesh_draws_its_boundary_faces_unchanged(slab):
    tris, parent = display_faces(slab)
    assert np.array_equal(tris, slab.boundary_faces()) and np.array_equal(parent, np.arange(len(tris)))


def test_a_bent_quadratic_surface_is_drawn_through_its_mid_edge_nodes(quadratic_slab, tmp_path, monkeypatch):
    import softsim.viz.surface as surface_module
    drawn = []

    def recording(verts, *args, **kwargs):  # the triangles handed to matplotlib, in mm
        drawn.append(np.asarray(verts))
        return Poly3DCollection(verts, *args, **kwargs)

    monkeypatch.setattr(surface_module, "Poly3DCollection", recording)
    mesh = quadratic_slab
    p = mesh.vertices.copy()
    p[:, 2] += 20.0 * p[:, 0] ** 2  # a bend; mid-edge nodes sit off the corner chords
    fig = render_surface(mesh, p, path=tmp_path / "q.png")
    (surface,) = [c for c in fig.axes[0].collections if isinstance(c, Poly3DCollection)]
    assert len(PolyCollection.get_facecolor(surface)) == 4 * len(mesh.boundary_faces())
    tris, _ = display_faces(mesh)
    assert np.allclose(drawn[0], p[tris] * 1e3, rtol=0, atol=1e-12)
    mids = np.setdiff1d(mesh.boundary_vertices(), mesh.corner_vertices())
    assert np.isin(mids, tris).all()  # every boundary mid-edge node is a drawn vertex
    assert (tmp_path / "q.png").stat().st_size > 0


def test_per_face_and_per_vertex_values_on_the_split_triangles(quadratic_slab):
    mesh = quadratic_slab
    tris, parent = display_faces(mesh)
    faces = mesh.boundary_faces()
    per_face = np.arange(len(faces), dtype=float)
    per_vertex = mesh.vertices[:, 0] * 1e3
    v = frame_face_values(mesh, mesh.vertices[None], faces, per_face, tris, parent)
    assert np.array_equal(v[0], per_face[parent])
    v = frame_face_values(mesh, mesh.vertices[None], faces, per_vertex, tris, parent)
    assert np.allclose(v[0], per_vertex[tris].mean(axis=1))
    fig = render_surface(mesh, values=per_face)
    assert fig is not None
    with pytest.raises(ValueError, match="per vertex"):
        render_surface(mesh, values=np.zeros(len(tris)))  # values per drawn triangle are not an input


def test_a_quadratic_mesh_animates(quadratic_slab, tmp_path, read_frames):
    frames = [quadratic_slab.vertices + np.array([0.01 * i, 0, 0]) for i in range(2)]
    out = render_gait_animation(quadratic_slab, frames, tmp_path / "q.gif", view="top", figsize=(3, 2), dpi=50)
    assert len(read_frames(out)) == 2
