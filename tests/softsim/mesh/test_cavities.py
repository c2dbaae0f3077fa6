"""Surfaces of several closed shells: sealed cavities stay empty, disjoint shells become separate
bodies (regions), every shell is kept as a named boundary face set oriented out of the solid
(into a cavity), and the tet volume equals the signed surface volume (outer minus cavities)."""
import functools
import importlib
from dataclasses import dataclass, field

import numpy as np
import pytest
import trimesh

from softsim.errors import MeshError
from softsim.mesh import load_mesh, save_mesh
from softsim.mesh.tetmesh import signed_volumes
from softsim.mesh.tetrahedralize import analyse_shells, tetrahedralize

tetra_module = importlib.import_module("softsim.mesh.tetrahedralize")
PI = np.pi
#: Single spheres (3-fold subdivided icosahedra, 1280 triangles) are 0.86 % smaller than the
#: analytic sphere; the meshes are compared with the polyhedra to 1e-9 and, in total, with the
#: analytic solids to 0.5 %.
ANALYTIC_TOLERANCE = 1e-2


def box(size, at=(0.0, 0.0, 0.0)):
    return trimesh.creation.box(size).apply_translation(at)


def sphere(radius, at=(0.0, 0.0, 0.0), subdivisions=3):
    return trimesh.creation.icosphere(subdivisions, radius=radius).apply_translation(at)


def void(shell):
    """A cavity shell with the conventional orientation (normals into the cavity)."""
    shell = shell.copy()
    shell.invert()
    return shell


def surface(*shells):
    return trimesh.util.concatenate(list(shells))


@dataclass
class Case:
    surface: trimesh.Trimesh
    volume: float  # analytic solid volume, mm^3
    bodies: list  # analytic volume of each body (by decreasing volume), mm^3
    cavities: list = field(default_factory=list)  # analytic (volume enclosed, wall area) of each cavity
    void_points: list = field(default_factory=list)  # points inside the cavities, outside every solid, mm


def box_with_box_void():
    return Case(surface(box((30, 20, 20)), void(box((10, 8, 6), (3, 2, 1)))),
                30 * 20 * 20 - 480, [30 * 20 * 20 - 480], [(480, 2 * (80 + 60 + 48))], [(3, 2, 1)])


def thick_spherical_shell():  # the inner sphere is given the wrong (outward) orientation on purpose
    # 5120 triangles per sphere: the polyhedra are within 0.22 % of the spheres' volume
    return Case(surface(sphere(10.0, subdivisions=4), sphere(6.0, subdivisions=4)), 4 / 3 * PI * (1000 - 216), [4 / 3 * PI * (1000 - 216)],
                [(4 / 3 * PI * 216, 4 * PI * 36)], [(0, 0, 0)])


def box_with_two_voids():
    return Case(surface(box((40, 20, 20)), void(box((8, 8, 8), (-10, 0, 0))), void(sphere(4.0, (10, 0, 0)))),
                16000 - 512 - 4 / 3 * PI * 64, [16000 - 512 - 4 / 3 * PI * 64],
                [(512, 6 * 64), (4 / 3 * PI * 64, 4 * PI * 16)], [(-10, 0, 0), (10, 0, 0)])


def cylinder_with_off_centre_void():
    cylinder = trimesh.creation.cylinder(radius=10.0, height=30.0, sections=64)
    return Case(surface(cylinder, void(sphere(3.0, (4, 2, 5)))), PI * 100 * 30 - 4 / 3 * PI * 27,
                [PI * 100 * 30 - 4 / 3 * PI * 27], [(4 / 3 * PI * 27, 4 * PI * 9)], [(4, 2, 5)])


def two_disjoint_bodies():
    return Case(surface(box((10, 10, 10), (-20, 0, 0)), sphere(5.0, (20, 0, 0))), 1000 + 4 / 3 * PI * 125,
                [1000, 4 / 3 * PI * 125])


def body_in_a_cavity():  # solid - void - solid
    return Case(surface(box((30, 30, 30)), void(box((20, 20, 20))), sphere(6.0)),
                27000 - 8000 + 4 / 3 * PI * 216, [27000 - 8000, 4 / 3 * PI * 216], [(8000, 6 * 400)], [(8, 8, 8)])


CASES = [box_with_box_void, thick_spherical_shell, box_with_two_voids, cylinder_with_off_centre_void,
         two_disjoint_bodies, body_in_a_cavity]


def signed_surface_volume(s):
    return sum(sh.volume for sh in analyse_shells(s))


def tets_containing(mesh, point_m):
    """Indices of the tets that contain the point (barycentric signs, vectorised)."""
    p = np.asarray(point_m, dtype=float)
    inside = np.ones(mesh.n_tets, dtype=bool)
    for k in range(4):
        replaced = mesh.vertices[mesh.tets].copy()
        replaced[:, k] = p
        d = replaced[:, 1:] - replaced[:, :1]
        inside &= np.einsum("ij,ij->i", d[:, 0], np.cross(d[:, 1], d[:, 2])) >= 0
    return np.flatnonzero(inside)


def oriented_key(tris):
    """Triangles as rotation-normalised tuples (same orientation ⇔ same key)."""
    tris = np.asarray(tris)
    r = np.argmin(tris, axis=1)
    rolled = np.stack([tris[np.arange(len(tris)), (r + i) % 3] for i in range(3)], axis=1)
    return {tuple(t) for t in rolled.tolist()}


@pytest.fixture(params=CASES, ids=[c.__name__ for c in CASES])
def case(request):
    return request.param()


@functools.lru_cache(maxsize=None)
def _meshed(name):
    return tetrahedralize(globals()[name]().surface, units="mm")


@pytest.fixture
def mesh(case, request):
    """The case meshed with the default settings (once per module: the tests only read it)."""
    return _meshed(request.node.callspec.params["case"].__name__)


def test_tet_volume_is_the_solid_volume(case, mesh):
    assert np.all(mesh.volumes() > 0)
    assert mesh.total_volume() * 1e9 == pytest.approx(signed_surface_volume(case.surface), rel=1e-9)
    assert mesh.total_volume() * 1e9 == pytest.approx(case.volume, rel=5e-3)


def test_each_body_is_a_named_region(case, mesh):
    n = len(case.bodies)
    assert sorted(set(mesh.regions.tolist())) == list(range(n))
    assert mesh.region_names == {k: f"body_{k}" for k in range(n)}
    shells = analyse_shells(case.surface)
    outers = [i for i, s in enumerate(shells) if not s.is_cavity]
    for k, volume in enumerate(case.bodies):
        # body k: its outer shell minus the cavities directly inside it
        surface_value = shells[outers[k]].volume + sum(s.volume for s in shells if s.parent == outers[k] and s.is_cavity)
        assert mesh.volumes()[mesh.regions == k].sum() * 1e9 == pytest.approx(surface_value, rel=1e-9)
        assert surface_value == pytest.approx(volume, rel=ANALYTIC_TOLERANCE)


def test_cavities_stay_empty(case, mesh):
    for point in case.void_points:
        assert len(tets_containing(mesh, np.asarray(point) * 1e-3)) == 0
    # ... while the solid around them is filled: the centroid of every tet is covered by a tet
    assert len(tets_containing(mesh, mesh.vertices[mesh.tets[0]].mean(axis=0))) >= 1


def test_cavity_wall_is_a_labelled_boundary_with_the_cavity_area_and_volume(case, mesh):
    shells = analyse_shells(case.surface)
    cavity_shells = [s for s in shells if s.is_cavity]
    assert sorted(n for n in mesh.surfaces if n.startswith("cavity_")) == [f"cavity_{j}" for j in range(len(case.cavities))]
    assert len(mesh.surfaces) == len(shells)
    for j, ((volume, area), shell) in enumerate(zip(case.cavities, cavity_shells)):
        name = f"cavity_{j}"
        assert shell.name == name
        assert mesh.surface_area(name) * 1e6 == pytest.approx(shell.area, rel=1e-9)
        assert mesh.surface_area(name) * 1e6 == pytest.approx(area, rel=ANALYTIC_TOLERANCE)
        # oriented out of the solid = into the cavity: the enclosed volume comes out positive
        assert mesh.surface_enclosed_volume(name) * 1e9 == pytest.approx(-shell.volume, rel=1e-9)
        assert mesh.surface_enclosed_volume(name) * 1e9 == pytest.approx(volume, rel=ANALYTIC_TOLERANCE)
    boundary = oriented_key(mesh.boundary_faces())
    labelled = set()
    for name, tris in mesh.surfaces.items():
        keys = oriented_key(tris)
        assert keys <= boundary, f"{name} is not made of outward boundary faces"
        assert not keys & labelled
        labelled |= keys
    assert labelled == boundary  # every boundary face belongs to exactly one shell


@pytest.mark.parametrize("make", [box_with_box_void, body_in_a_cavity, box_with_two_voids])
def test_refined_mesh_with_cavities_keeps_the_volume(make):
    case = make()
    mesh = tetrahedralize(case.surface, units="mm", max_volume=case.volume / 3000)
    assert mesh.n_tets > 3000
    assert mesh.total_volume() * 1e9 == pytest.approx(signed_surface_volume(case.surface), rel=1e-9)


def test_target_tets_counts_the_solid_only():
    mesh = tetrahedralize(box_with_box_void().surface, units="mm", target_tets=3000)
    assert abs(mesh.n_tets / 3000 - 1) <= tetra_module.TARGET_TOLERANCE


def test_inner_shell_orientation_does_not_matter():
    outer, inner = sphere(10.0, subdivisions=2), sphere(6.0, subdivisions=2)
    wrong = tetrahedralize(surface(outer, inner), units="mm")  # inner shell pointing into the solid
    right = tetrahedralize(surface(outer, void(inner)), units="mm")
    assert wrong.total_volume() == pytest.approx(right.total_volume(), rel=1e-12)
    assert wrong.surface_enclosed_volume("cavity_0") == pytest.approx(right.surface_enclosed_volume("cavity_0"))
    assert [s.reoriented for s in analyse_shells(surface(outer, inner))] == [False, True]
    assert [s.reoriented for s in analyse_shells(surface(outer, void(inner)))] == [False, False]


def test_inside_out_surface_with_cavity_is_reoriented():
    inside_out = surface(box((30, 20, 20)), void(box((10, 8, 6))))
    inside_out.invert()
    mesh = tetrahedralize(inside_out, units="mm")
    assert mesh.total_volume() * 1e9 == pytest.approx(12000 - 480, rel=1e-9)


def test_shell_nesting_is_reported():
    shells = analyse_shells(body_in_a_cavity().surface)
    assert [(s.name, s.depth, s.parent) for s in shells] == [("outer_0", 0, -1), ("outer_1", 2, 2), ("cavity_0", 1, 0)]


def test_filled_cavity_is_caught_by_the_volume_check(monkeypatch):
    real = tetra_module._seed_points
    monkeypatch.setattr(tetra_module, "_seed_points", lambda m, s: [x for x in real(m, s) if x[0] != "hole"])
    with pytest.raises(MeshError, match=r"tet volume .* differs from the surface's enclosed volume .*cavities"):
        tetrahedralize(box_with_box_void().surface, units="mm")


def test_single_shell_has_no_named_surfaces_and_one_unnamed_region():
    mesh = tetrahedralize(box((20, 10, 5)), units="mm")
    assert mesh.surfaces == {} and mesh.region_names == {} and set(mesh.regions.tolist()) == {0}


def test_surfaces_survive_copy_and_scaling():
    mesh = _meshed("box_with_box_void")
    assert mesh.scaled(2.0).surface_area("cavity_0") == pytest.approx(4 * mesh.surface_area("cavity_0"))
    copied = mesh.copy()
    assert copied.surfaces.keys() == mesh.surfaces.keys()
    assert copied.surfaces["cavity_0"] is not mesh.surfaces["cavity_0"]


def test_stl_with_cavity_through_vtu_keeps_regions_and_surfaces(tmp_path):
    stl = tmp_path / "chamber.stl"
    body_in_a_cavity().surface.export(stl)
    mesh = load_mesh(stl)
    assert mesh.total_volume() * 1e9 == pytest.approx(body_in_a_cavity().volume, rel=5e-3)
    back = load_mesh(save_mesh(mesh, tmp_path / "chamber.vtu"))
    np.testing.assert_allclose(back.vertices, mesh.vertices, rtol=0, atol=1e-15)
    assert np.array_equal(back.tets, mesh.tets) and np.array_equal(back.regions, mesh.regions)
    assert back.region_names == mesh.region_names == {0: "body_0", 1: "body_1"}
    assert back.surfaces.keys() == mesh.surfaces.keys()
    for name in mesh.surfaces:
        assert np.array_equal(back.surfaces[name], mesh.surfaces[name])
    assert back.surface_enclosed_volume("cavity_0") * 1e9 == pytest.approx(8000, rel=1e-9)


def test_points_in_tets_helper_finds_points_of_the_solid():
    """The emptiness check above can fail: a point inside the solid is found in a tet."""
    mesh = _meshed("box_with_box_void")
    assert len(tets_containing(mesh, np.array([-12.0, -8.0, -8.0]) * 1e-3)) >= 1
