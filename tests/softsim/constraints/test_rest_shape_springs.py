"""Soft attachments (SOFA's RestShapeSpringsForceField): zero-length springs to targets."""
import numpy as np
import pytest

from softsim import Material, Scene, SoftBody, RestShapeSprings
from softsim.mesh import box_mesh


def _block(youngs_modulus=1e5, gravity=(0.0, 0.0, -9.81)):
    mesh = box_mesh((0, 0, 0), (0.02, 0.02, 0.01), (2, 2, 1))
    return Scene(SoftBody(mesh, Material(youngs_modulus, 0.3, 1000.0)), gravity=gravity)


def test_a_stiff_block_hanging_on_springs_sags_by_its_weight_over_their_stiffness():
    scene = _block(youngs_modulus=1e10)           # practically rigid
    k = 50.0                                       # N/m per spring
    springs = scene.add(RestShapeSprings(box=((-1, -1, 0.01 - 1e-9), (1, 1, 1)), stiffness=k))
    assert scene.solve_static("springs: ").converged
    weight = scene.body.masses.sum() * 9.81
    sag = springs.targets[:, 2] - scene.body.positions[springs.vertices, 2]
    assert sag == pytest.approx(np.full(len(sag), weight / (k * len(sag))), rel=1e-5)   # the body is stiff, not rigid
    np.testing.assert_allclose(springs.forces(scene.body.positions).sum(axis=0), [0, 0, weight], rtol=1e-9, atol=1e-9 * weight)


def test_moving_the_targets_moves_the_body_with_them():
    scene = _block(gravity=None)
    springs = scene.add(RestShapeSprings(box=((-1, -1, -1), (1, 1, 1)), stiffness=1e3))
    shift = np.array([0.004, -0.002, 0.001])
    springs.set_targets(springs.targets + shift)
    assert scene.solve_static("moved targets: ").converged
    moved = scene.body.positions - scene.body.rest_positions
    # every vertex is on a spring and nothing else loads the body: it follows the targets rigidly
    assert np.abs(moved - shift).max() < 1e-9


@pytest.mark.parametrize("kwargs, message", [
    ({"vertices": [0], "stiffness": -1.0}, "stiffness must be positive"),
    ({"vertices": [10_000]}, "out of range"),
    ({"box": ((5, 5, 5), (6, 6, 6))}, "selects no vertex"),
    ({"vertices": [0, 1], "targets": np.zeros((3, 3))}, "targets must be"),
])
def test_bad_springs_are_refused_with_the_reason(kwargs, message):
    scene = _block()
    with pytest.raises(ValueError, match=message):
        scene.add(RestShapeSprings(**kwargs))
