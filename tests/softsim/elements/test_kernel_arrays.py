"""The arrays the element kernels take (softsim.elements.kinematics) are flat scalar ndarrays, so
that a body's start-up compiles no vector or matrix copy kernel of Taichi's (one per shape)."""
import numpy as np
import pytest
from taichi.lang import _ndarray

import softsim
from softsim.body import SoftBody
from softsim.material import Material
from softsim.mesh.quadratic import to_quadratic


@pytest.mark.parametrize("order", [1, 2])
def test_a_body_computes_without_copying_a_vector_or_matrix_ndarray(monkeypatch, order):
    copies = []
    for name in ("_ndarray_matrix_from_numpy", "_ndarray_matrix_to_numpy"):
        original = getattr(_ndarray.Ndarray, name)

        def recorded(self, *args, _original=original, _name=name):
            copies.append(_name)
            return _original(self, *args)
        monkeypatch.setattr(_ndarray.Ndarray, name, recorded)
    mesh = softsim.box_mesh((0, 0, 0), (0.06, 0.01, 0.01), (3, 1, 1))
    body = SoftBody(mesh if order == 1 else to_quadratic(mesh), Material(1e6, 0.3, 1000.0))
    body.displacements = 1e-4 * np.random.default_rng(0).standard_normal((body.n_vertices, 3))
    energy, gradient = body.elastic_energy_and_gradient()
    hessians = body.projected_element_hessians()
    body.element.roundoff_force()
    body.deformation_gradients()
    body.corotated_rest_hessians()
    assert np.isfinite(energy) and np.isfinite(gradient).all() and np.isfinite(hessians).all()
    assert copies == []
