"""Patch test: a homogeneous deformation x = A X + c imposed on the boundary is reproduced exactly
at the interior vertices (uniform stress has no divergence, for any hyperelastic model)."""
import numpy as np
import pytest

import softsim
from softsim.body import SoftBody
from softsim.constraints import FixedRegion
from softsim.material import Material
from softsim.scene import Scene


@pytest.mark.parametrize("model", ["stable_neo_hookean", "corotational"])
def test_affine_boundary_motion_is_reproduced_inside(model):
    rng = np.random.default_rng(0)
    mesh = softsim.box_mesh((0, 0, 0), (0.02, 0.02, 0.02), (3, 3, 3))
    X = mesh.vertices.copy()
    boundary = np.flatnonzero(np.any(np.isclose(X, 0.0) | np.isclose(X, 0.02), axis=1))
    interior = np.setdiff1d(np.arange(len(X)), boundary)
    assert len(interior) == 8
    X[interior] += 1.5e-3 * rng.uniform(-1, 1, (len(interior), 3))  # an irregular patch
    mesh = softsim.TetMesh.from_arrays(X, mesh.tets, mesh.regions)
    body = SoftBody(mesh, Material(1e5, 0.4, model=model))
    scene = Scene(body)
    region = scene.add(FixedRegion(vertices=boundary))
    A = np.array([[1.15, 0.05, -0.02], [0.03, 0.9, 0.08], [-0.04, 0.02, 1.05]])
    c = np.array([2e-4, -3e-4, 1e-4])  # small enough that the first iterate inverts nothing
    region.set_targets(X[boundary] @ A.T + c)
    result = scene.solve_static()
    assert result.converged and result.iterations > 0
    x = body.positions
    expected = X[interior] @ A.T + c
    assert np.abs(x[interior] - expected).max() < 1e-9 * 0.02
