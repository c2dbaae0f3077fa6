"""The inchworm with quadratic (10-node) tets: ``element_order=2`` makes the quadratic version of
the shipped mesh (mid-edge nodes at the midpoints: the body is polyhedral), keeps its provenance
and mirror symmetry, fixes every node of the leg boxes and embeds the cables with quadratic shape
functions; the linear default is unchanged; a wrong order is refused."""
import numpy as np
import pytest

from softsim.apps.inchworm import Inchworm, InchwormParams, make_inchworm_mesh
from softsim.apps.inchworm.body import cable_path_mm, front_box_mm, quadratic_inchworm_mesh
from softsim.units import MM


@pytest.fixture(scope="module")
def linear_mesh():
    return make_inchworm_mesh(target_tets=600)


def test_the_quadratic_mesh_of_a_shipped_one_keeps_its_provenance_and_symmetry(linear_mesh):
    mesh = make_inchworm_mesh(target_tets=600, order=2)
    assert mesh.order == 2 and mesh.n_tets == linear_mesh.n_tets
    assert np.array_equal(mesh.corner_tets, linear_mesh.tets) and np.array_equal(mesh.regions, linear_mesh.regions)
    assert mesh.provenance["element_order"] == 2 and mesh.provenance["source"] == "shipped"
    assert mesh.provenance["linear_sha256"] == linear_mesh.provenance["sha256"]
    assert mesh.total_volume() == pytest.approx(linear_mesh.total_volume(), rel=1e-12)
    mirrored = mesh.vertices * [1, -1, 1]  # mirror symmetric about y = 0, mid-edge nodes included
    key = lambda x: np.lexsort(np.round(x * 1e9).T)  # noqa: E731
    assert np.allclose(mirrored[key(mirrored)], mesh.vertices[key(mesh.vertices)], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="order must be 1"):
        make_inchworm_mesh(target_tets=600, order=3)


def test_a_quadratic_robot_fixes_every_leg_node_and_embeds_its_cables_quadratically(linear_mesh):
    robot = Inchworm(InchwormParams(target_tets=600, element_order=2, warm_start=False))
    assert robot.body.order == 2 and robot.mesh_info["source"] == "shipped"
    lo, hi = (np.asarray(b) * MM for b in front_box_mm(robot.params.body))
    inside = np.flatnonzero(np.all((robot.mesh.vertices >= lo) & (robot.mesh.vertices <= hi), axis=1))
    assert np.array_equal(robot.front.vertices, inside) and (inside >= linear_mesh.n_vertices).any()
    # the cable points, embedded with the 10 quadratic shape functions, sit on the cable path at rest
    for side, cable in zip(("left", "right"), robot.cables):
        path = cable_path_mm(robot.params.body, side)[::-1] * MM
        assert np.allclose(cable.points(), path, rtol=0, atol=1e-15)
    assert np.allclose(robot.state(), 0.0, atol=1e-12)
    robot.reset(0.01, -0.02, 0.3)
    assert np.allclose(robot.state(), [0.01, -0.02, 0.3], atol=1e-12)


def test_the_order_must_match_a_given_mesh(linear_mesh):
    with pytest.raises(ValueError, match="element_order must be 1"):
        InchwormParams(element_order=3)
    with pytest.raises(ValueError, match="pass element_order=2"):
        Inchworm(InchwormParams(target_tets=600, warm_start=False), mesh=quadratic_inchworm_mesh(linear_mesh))
    assert Inchworm(InchwormParams(target_tets=600, element_order=2, warm_start=False),
                    mesh=linear_mesh).mesh.order == 2  # a linear mesh given: made quadratic
    assert InchwormParams().element_order == 1  # the default is still linear


@pytest.mark.slow
def test_a_quadratic_robot_walks_straight_on_equal_pulls():
    robot = Inchworm(InchwormParams(target_tets=600, element_order=2, warm_start=False))
    s = robot.step(10 * MM, 10 * MM).state
    assert s[0] > 5 * MM and abs(s[1]) < 1e-6 * MM and abs(s[2]) < 1e-8
