"""Partial Dirichlet conditions: fixed components (rollers), symmetry planes."""
import numpy as np
import pytest

from softsim import FixedBox, Material, PointLoad, Scene, SoftBody, SymmetryPlane
from softsim.constraints.fixed import parse_axes
from softsim.mesh import TetMesh, box_mesh

E, NU = 2e5, 0.3


def _mirrored(mesh: TetMesh, axis: int) -> TetMesh:
    """``mesh`` and its mirror image through the plane x[axis] = 0, merged on that plane: a mesh
    exactly symmetric about it (the diagonals of box_mesh's cells are not)."""
    v, t = mesh.vertices, mesh.tets
    mirror = v.copy()
    mirror[:, axis] *= -1
    on_plane = np.isclose(v[:, axis], 0.0, atol=1e-12)
    new_ids = np.where(on_plane, np.arange(len(v)), len(v) + np.cumsum(~on_plane) - 1)
    vertices = np.vstack([v, mirror[~on_plane]])
    tets = np.vstack([t, new_ids[t]])
    regions = np.concatenate([mesh.regions, mesh.regions])
    return TetMesh.from_arrays(vertices, tets, regions, fix_orientation=True)


def test_axes_are_parsed_from_letters_or_indices_and_bad_ones_are_named():
    assert parse_axes("xyz") == (0, 1, 2) and parse_axes("zx") == (0, 2) and parse_axes((1,)) == (1,)
    for bad in ("w", "", (3,), None):
        with pytest.raises(ValueError, match="axes"):
            parse_axes(bad, "roller")


def test_a_quarter_model_with_two_symmetry_planes_equals_the_whole_body():
    """A block standing on a clamped base, loaded symmetrically on top: the quarter x, y >= 0 with
    symmetry planes x = 0 and y = 0 reproduces the full model (mirrored mesh) to solver tolerance."""
    quarter_mesh = box_mesh((0, 0, 0), (0.02, 0.015, 0.03), (2, 2, 3))
    full_mesh = _mirrored(_mirrored(quarter_mesh, 0), 1)
    top_load = np.array([0.3, 0.2, -2.0])   # N per full-model top vertex away from the planes

    def solve(mesh, quarter):
        scene = Scene(SoftBody(mesh, Material(E, NU, 1000.0)), gravity=(0.0, 0.0, -9.81))
        scene.add(FixedBox((-1, -1, -1e-9), (1, 1, 1e-9)))
        X = mesh.vertices
        top = np.flatnonzero(np.isclose(X[:, 2], 0.03))
        # a symmetric load field: f(x, y) = (a x, b y, c) per vertex; on a plane vertex the quarter
        # carries the share the full body's two mirror images would (half, or a quarter on the axis)
        share = np.ones(len(top))
        if quarter:
            share *= np.where(np.isclose(X[top, 0], 0.0), 0.5, 1.0) * np.where(np.isclose(X[top, 1], 0.0), 0.5, 1.0)
            scene.add(SymmetryPlane("x", 0.0))
            scene.add(SymmetryPlane("y", 0.0))
        force = np.column_stack([top_load[0] * X[top, 0] / 0.02, top_load[1] * X[top, 1] / 0.015,
                                 np.full(len(top), top_load[2])]) * share[:, None]
        scene.add(PointLoad(top, force))
        assert scene.solve_static("symmetry: ").converged
        return scene.body.positions

    x_quarter = solve(quarter_mesh, True)
    x_full = solve(full_mesh, False)
    # the quarter's vertices are the first ones of the full mesh (mirroring appends)
    scale = np.abs(x_full - full_mesh.vertices).max()
    assert scale > 1e-4    # it deforms visibly (m): the comparison is not of two rest shapes
    error = np.abs(x_full[: quarter_mesh.n_vertices] - x_quarter).max()
    assert error < 1e-6 * scale, (error, scale)
    # the symmetry planes hold their normal component and let the others slide
    on_x = np.isclose(quarter_mesh.vertices[:, 0], 0.0)
    assert np.all(x_quarter[on_x, 0] == 0.0) and np.abs(x_quarter[on_x, 1:] - quarter_mesh.vertices[on_x, 1:]).max() > 1e-6


def test_a_roller_fixes_one_component_only():
    """A block on rollers at z = 0 (z fixed) and pinned against sliding by a symmetry plane each
    in x and y, under its weight: uniaxial compression, so the base spreads sideways freely."""
    mesh = box_mesh((0, 0, 0), (0.01, 0.01, 0.02), (2, 2, 4))
    scene = Scene(SoftBody(mesh, Material(E, NU, 1000.0)), gravity=(0.0, 0.0, -9.81))
    roller = scene.add(FixedBox((-1, -1, -1e-9), (1, 1, 1e-9), axes="z", name="roller"))
    scene.add(SymmetryPlane(0))
    scene.add(SymmetryPlane(1))
    assert scene.solve_static("rollers: ").converged
    x, X = scene.body.positions, mesh.vertices
    base = roller.vertices
    assert np.all(x[base, 2] == X[base, 2])
    spread = x[base, 0].max() - X[base, 0].max()
    assert spread > 0   # the base's far corner moved outwards: x was free (the weight squeezes the base)
