"""Corotational elasticity: the rotation comes from the polar decomposition of F, so an element's
energy and nodal forces do not depend on the order in which its vertices are listed."""
import numpy as np

import softsim
from softsim.body import SoftBody
from softsim.errors import InvertedElementError
from softsim.material import Material

from _material_helpers import random_rotations

import pytest

EVEN_PERMUTATIONS = [(0, 1, 2, 3), (1, 2, 0, 3), (2, 0, 1, 3), (1, 0, 3, 2), (3, 2, 1, 0), (0, 2, 3, 1)]


def one_tet_body(order):
    X = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.002, 0.012, 0.0], [0.001, 0.003, 0.009]])
    tets = np.array([order])
    mesh = softsim.TetMesh.from_arrays(X, tets, np.zeros(1, int))
    return SoftBody(mesh, Material(1e5, 0.4, model="corotational"))


def test_element_response_does_not_depend_on_vertex_order():
    rng = np.random.default_rng(0)
    Q = random_rotations(rng, 1)[0]
    X = one_tet_body(EVEN_PERMUTATIONS[0]).positions
    x = (X + 0.002 * rng.standard_normal(X.shape)) @ Q.T  # a deformation plus a large rotation
    energies, gradients = [], []
    for order in EVEN_PERMUTATIONS:
        body = one_tet_body(order)
        assert np.all(body.mesh.tets[0] == order)  # orientation kept: the order really changed
        body.positions = x
        energies.append(body.elastic_energy())
        gradients.append(body.elastic_gradient())
    assert energies[0] > 0
    assert np.allclose(energies, energies[0], rtol=1e-12)
    for g in gradients:
        assert np.allclose(g, gradients[0], rtol=0, atol=1e-10 * np.abs(gradients[0]).max())


def test_inverted_element_raises():
    body = one_tet_body(EVEN_PERMUTATIONS[0])
    x = body.positions
    x[3, 2] *= -1.0  # push the apex through the base
    body.positions = x
    with pytest.raises(InvertedElementError, match="element 0 inverted"):
        body.check_elements()


def test_the_inchworm_refuses_the_corotational_model_at_its_full_input_range():
    """Without a volume barrier the corotational elements at the cable eyelets collapse (det F
    0.13 at 22.7 mm) and the solves stall at 63-91 % of 25-30 mm pulls: the robot says so and
    names the model that works, instead of failing pull by pull."""
    from softsim.apps.inchworm.robot import COROTATIONAL_MAX_SHORTENING_MM, InchwormParams
    with pytest.raises(ValueError, match="corotational model cannot reach .* 0-30 mm.*stable_neo_hookean"):
        InchwormParams(material_model="corotational")
    ok = InchwormParams(material_model="corotational", max_shortening_mm=COROTATIONAL_MAX_SHORTENING_MM)
    assert ok.material_model == "corotational"


def test_a_line_search_stopped_by_inversion_names_the_cause(monkeypatch):
    """When every trial step of the line search inverts an element (the inchworm's pulls beyond
    ~23 mm with the corotational model: 20 of 20), the error says so and names the model that
    survives inversion, instead of a bare 'line search failed'."""
    from softsim.constraints import FixedBox
    from softsim.errors import SolverDivergedError
    from softsim.forces import PointLoad
    from softsim.mesh import beam_mesh
    from softsim.scene import Scene
    scene = Scene(SoftBody(beam_mesh(0.1, 0.02, 0.02, 4, 1), Material(1e5, 0.45, model="corotational")),
                  max_load_halvings=0)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    scene.add(PointLoad([scene.body.n_vertices - 1], (0.0, 0.0, -1.0)))
    monkeypatch.setattr(scene.elastic_term, "is_valid", lambda x: False)   # every trial point "inverts"
    with pytest.raises(SolverDivergedError, match="20 of 20 trial steps inverted an element, which the "
                                                  "corotational model cannot represent.*stable_neo_hookean"):
        scene.solve_static()
