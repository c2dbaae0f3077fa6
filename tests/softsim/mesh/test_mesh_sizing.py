"""Mesh sizing: the default density follows the body's thinnest wall and its size, and a mesh too
coarse for its thinnest wall is named in one warning (softsim.mesh.sizing)."""
import warnings

import numpy as np
import pytest
import trimesh

from softsim.mesh import tetrahedralize
from softsim.mesh.sizing import (DEFAULT_MAX_TETS, ELEMENTS_THROUGH_THICKNESS, coarse_mesh_warning, default_element_size,
                                 elements_across_thin_walls, regular_tet_edge, wall_rays, regular_tet_volume, wall_thickness)


def bar():
    return trimesh.creation.box((80.0, 15.0, 15.0))


def test_regular_tet_volume_and_edge_are_inverse():
    assert regular_tet_volume(1.0) == pytest.approx(1 / (6 * np.sqrt(2)))
    assert regular_tet_edge(regular_tet_volume(2.5)) == pytest.approx(2.5)


@pytest.mark.parametrize("extents, thinnest", [((80.0, 15.0, 15.0), 15.0), ((80.0, 40.0, 3.0), 3.0)])
def test_wall_thickness_of_boxes_is_their_smallest_extent(extents, thinnest):
    assert wall_thickness(trimesh.creation.box(extents)) == pytest.approx(thinnest, rel=1e-6)


def test_wall_thickness_of_a_hollow_sphere_is_its_wall():
    outer = trimesh.creation.icosphere(4, radius=20.0)
    inner = trimesh.creation.icosphere(4, radius=10.0)
    shell = trimesh.util.concatenate([outer, inner])
    from softsim.mesh.tetrahedralize import check_surface
    assert wall_thickness(check_surface(shell)) == pytest.approx(10.0, rel=0.03)   # the cavity flipped first


def test_the_default_rule_takes_the_smaller_bound():
    size = default_element_size(bar())                     # diagonal 82.8 / 20 = 4.14 < 15 / 3
    assert size.rule == "diagonal" and size.edge == pytest.approx(np.sqrt(80 ** 2 + 2 * 15 ** 2) / 20)
    plate = default_element_size(trimesh.creation.box((30.0, 20.0, 3.0)))
    assert plate.rule == "thickness" and plate.edge == pytest.approx(1.0)
    assert "thinnest wall 3 mm / 3" in plate.describe("mm")
    wide = default_element_size(trimesh.creation.box((80.0, 40.0, 3.0)))   # 1 mm would be ~180k tets
    assert wide.rule == "tet cap" and 9600 / (0.45 * wide.max_volume) == pytest.approx(DEFAULT_MAX_TETS)


def test_the_default_bar_mesh_resolves_its_thinnest_dimension():
    with warnings.catch_warnings():
        warnings.simplefilter("error")                     # the default mesh is not called coarse
        mesh = tetrahedralize(bar(), units="mm")
    assert mesh.n_tets > 1000                              # not the 24 tets of the bare surface
    from softsim.mesh.tetrahedralize import check_surface
    across = elements_across_thin_walls(mesh.vertices * 1e3, mesh.tets, wall_rays(check_surface(bar())))
    assert across >= ELEMENTS_THROUGH_THICKNESS
    assert mesh.total_volume() == pytest.approx(18000e-9, rel=1e-9)


def test_a_coarse_mesh_is_named_in_one_warning():
    with pytest.warns(UserWarning, match=r"too coarse to be trusted: 24 tets give about 0\.\d+ elements "
                                         r"through the thinnest wall \(15 mm\)"):
        tetrahedralize(bar(), units="mm", max_volume=5000.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tetrahedralize(bar(), units="mm", max_volume=20.0)  # edge ~ 4 mm: 3-4 elements across 15 mm


def test_elements_across_the_thin_wall_are_counted_with_the_local_tets():
    """A grid plate with 4 cells through its 3 mm: ~3 mean tet edges across, not coarse; 1 cell: coarse."""
    surface = trimesh.creation.box((30.0, 20.0, 3.0))
    rays = wall_rays(surface)
    nodes, tets = _grid_tets((30.0, 20.0, 3.0), (40, 27, 4))
    assert elements_across_thin_walls(nodes, tets, rays) == pytest.approx(3.0 / _mean_edge(nodes, tets), rel=0.35)
    assert coarse_mesh_warning(nodes, tets, rays) is None
    coarse_nodes, coarse_tets = _grid_tets((30.0, 20.0, 3.0), (10, 7, 1))
    assert "too coarse" in coarse_mesh_warning(coarse_nodes, coarse_tets, rays, "mm")


def _grid_tets(extents, cells):
    """A box of cells split into 6 tets each (Kuhn), centred at the origin."""
    from softsim.mesh import box_mesh
    half = np.asarray(extents) / 2
    mesh = box_mesh(-half, half, cells)
    return mesh.vertices, mesh.tets


def _mean_edge(nodes, tets):
    c = nodes[tets]
    return np.mean([np.linalg.norm(c[:, a] - c[:, b], axis=1) for a, b in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]])


def test_explicit_sizes_are_meshed_as_before():
    # the explicit path hands TetGen exactly max_volume (no default rule involved)
    from softsim.mesh.tetrahedralize import _run_tetgen, check_surface
    surface = check_surface(bar())
    nodes, tets = _run_tetgen(np.asarray(surface.vertices, float), np.asarray(surface.faces, np.int32), 20.0, 1.5, 10.0)
    mesh = tetrahedralize(bar(), units="mm", max_volume=20.0)
    assert mesh.n_tets == len(tets)


def two_cubes():
    """Two disjoint 10 mm cubes: body_0 at the origin, body_1 (equal volume: the second) at x = 20."""
    a = trimesh.creation.box((10.0, 10.0, 10.0))
    b = trimesh.creation.box((10.0, 10.0, 10.0))
    b.apply_translation((20.0, 0.0, 0.0))
    return trimesh.util.concatenate([a, b])


def _mean_edge_of(mesh, region):
    c = mesh.vertices[mesh.tets[mesh.regions == region]] * 1e3
    return float(np.mean([np.linalg.norm(c[:, a] - c[:, b], axis=1) for a, b in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]]))


def test_region_sizes_refine_the_named_body_only():
    plain = tetrahedralize(two_cubes(), units="mm", max_volume=5.0)
    sized = tetrahedralize(two_cubes(), units="mm", max_volume=5.0, region_sizes={"body_1": 1.0})
    counts = [np.bincount(m.regions, minlength=2) for m in (plain, sized)]
    assert counts[1][0] == pytest.approx(counts[0][0], rel=0.1)   # the other body keeps its size
    assert counts[1][1] > 10 * counts[0][1]
    assert _mean_edge_of(sized, 1) < 1.0 < _mean_edge_of(sized, 0)   # TetGen's bound: tets no larger than 1 mm's
    assert sized.total_volume() == pytest.approx(2000e-9, rel=1e-9)


def test_region_sizes_name_real_bodies_of_a_multi_body_surface():
    from softsim.errors import MeshError
    with pytest.raises(MeshError, match=r"names \['body_7'\], not bodies of this surface: \['body_0', 'body_1'\]"):
        tetrahedralize(two_cubes(), units="mm", region_sizes={"body_7": 1.0})
    with pytest.raises(MeshError, match="needs a surface of several bodies"):
        tetrahedralize(bar(), units="mm", region_sizes={"body_0": 1.0})
    with pytest.raises(MeshError, match="positive finite length"):
        tetrahedralize(two_cubes(), units="mm", region_sizes={"body_1": -1.0})
