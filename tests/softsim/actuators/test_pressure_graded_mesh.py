"""A mesh graded towards the cavity reaches Lamé's thick sphere within 1 % on one mesh, where a
uniform mesh of the same tet count does not.

The grading comes from the surface alone: the cavity wall tessellated finely (128 segments), the
outer sphere coarsely (32), and TetGen's radius-edge bound grows the tets away from the cavity
(``softsim.mesh`` has no sizing field: see docs/physics.md, "Meshing: sizes"). Same octant, pressure
and material as ``test_pressure_verification.py`` (a = 10 mm, b = 20 mm, E = 100 kPa, ν = 0.3).
"""
import numpy as np
import pytest
import trimesh

import test_pressure_verification as lame
from softsim.mesh import tetrahedralize


def octant(inner_segments, outer_segments, target_tets):
    from manifold3d import Manifold
    shell = ((Manifold.sphere(lame.B_MM, outer_segments) - Manifold.sphere(lame.A_MM, inner_segments))
             ^ Manifold.cube((lame.B_MM + 1,) * 3))
    m = shell.to_mesh()
    return tetrahedralize(trimesh.Trimesh(np.asarray(m.vert_properties)[:, :3], np.asarray(m.tri_verts)),
                          target_tets=target_tets, units="mm")


def inner_wall_ratio(mesh, monkeypatch):
    """u_r(a) / Lamé, averaged over the cavity wall's vertices."""
    E, nu, p = 1e5, 0.3, 10.0
    monkeypatch.setattr(lame, "octant_mesh", lambda *_: mesh)
    scene, cavity, inner = lame.octant_scene(None, None, E, nu)
    cavity.set_pressure(p)
    assert scene.solve_static().converged
    X, u = scene.body.rest_positions, scene.displacements
    r = np.linalg.norm(X[inner], axis=1)
    radial = np.einsum("ij,ij->i", u[inner], X[inner] / r[:, None])
    return float(np.mean(radial / lame.lame_radial_displacement(r, p, E, nu)))


def test_a_cavity_graded_mesh_reaches_lame_within_one_percent(monkeypatch):
    uniform = octant(64, 64, 19500)
    graded = octant(128, 32, 16000)
    assert graded.n_tets < uniform.n_tets < 1.2 * graded.n_tets      # about the same count
    uniform_error = abs(inner_wall_ratio(uniform, monkeypatch) - 1)
    graded_error = abs(inner_wall_ratio(graded, monkeypatch) - 1)
    print(f"\nuniform {uniform.n_tets} tets: {100 * uniform_error:.2f} %; graded {graded.n_tets} tets: "
          f"{100 * graded_error:.2f} %")
    assert graded_error < 0.01 < uniform_error
