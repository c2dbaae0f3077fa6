"""Shipped inchworm meshes: the package's files are what make_inchworm_mesh returns, verified by
their content hash, independent of the mesh cache; regenerating with another mesher warns."""
import importlib
import json
import shutil

import meshio
import numpy as np
import pytest

from softsim.errors import MeshError
from softsim.apps.inchworm import InchwormBodyParams, make_inchworm_mesh
from softsim.mesh import cache as mesh_cache
from softsim.apps.inchworm import rebuild, shipped

pytestmark = pytest.mark.usefixtures("isolated_cache")   # every test: an empty mesh cache of its own

# the module (the package re-exports its function under the same name)
tetrahedralize_module = importlib.import_module("softsim.mesh.tetrahedralize")

def read_vtu(path):
    """The raw arrays of a shipped VTU, read with meshio only."""
    m = meshio.read(path)
    return m.points, m.cells_dict["tetra"], m.cell_data_dict["region"]["tetra"]


@pytest.fixture
def package_copy(tmp_path, monkeypatch):
    """A copy of the shipped meshes that the loader uses instead of the package's."""
    folder = tmp_path / "meshes"
    shutil.copytree(shipped.DATA_DIR, folder, ignore=shutil.ignore_patterns("warm_start"))
    monkeypatch.setattr(shipped, "DATA_DIR", folder)
    return folder


@pytest.fixture
def different_mesher(monkeypatch):
    """TetGen as another version might behave: the same call gives another (finer) mesh."""
    original = tetrahedralize_module.tetrahedralize

    def other(surface, **kwargs):
        kwargs["radius_edge"] = 1.3
        return original(surface, **kwargs)
    monkeypatch.setattr(tetrahedralize_module, "tetrahedralize", other)


@pytest.mark.parametrize("target", shipped.SHIPPED_TARGETS)
def test_every_shipped_size_is_in_the_package_with_its_provenance(target):
    info = json.loads((shipped.DATA_DIR / f"inchworm_{target}.json").read_text())
    points, tets, regions = read_vtu(shipped.DATA_DIR / info["file"])
    assert info["settings"]["target_tets"] == target and info["generator"]["params"] == InchwormBodyParams().as_dict()
    assert (len(tets), len(points)) == (info["n_tets"], info["n_vertices"])
    assert shipped.content_hash(points, tets, regions) == info["sha256"]
    assert set(info["versions"]) == set(shipped.MESHER_PACKAGES)
    assert set(np.unique(regions)) == {0, 1, 2}


def test_shipped_files_stay_small():
    total = sum(p.stat().st_size for p in shipped.DATA_DIR.rglob("*") if p.is_file())
    assert total < 5e6


@pytest.mark.parametrize("target", [600, 3000])
def test_make_inchworm_mesh_returns_the_shipped_file(target):
    info = json.loads((shipped.DATA_DIR / f"inchworm_{target}.json").read_text())
    mesh = make_inchworm_mesh(target_tets=target)
    points, tets, regions = read_vtu(shipped.DATA_DIR / info["file"])
    assert np.array_equal(mesh.vertices, points) and np.array_equal(mesh.tets, tets)
    assert np.array_equal(mesh.regions, regions)
    assert mesh.provenance["source"] == "shipped" and mesh.provenance["sha256"] == shipped.mesh_hash(mesh)
    assert mesh.region_names == {0: "front", 1: "grid", 2: "rear"}


def test_loading_is_independent_of_the_mesh_cache(isolated_cache, monkeypatch):
    # a cache entry under the very key of the default mesh holding another mesh is never read
    expected = make_inchworm_mesh(target_tets=3000)

    def poisoned(*args, **kwargs):
        raise AssertionError("the mesh cache was consulted for a shipped mesh")
    monkeypatch.setattr(mesh_cache, "load", poisoned)
    monkeypatch.setattr(mesh_cache, "store", poisoned)
    again = make_inchworm_mesh(target_tets=3000)
    assert np.array_equal(again.tets, expected.tets)
    assert not isolated_cache.exists() or not any(isolated_cache.iterdir())


def test_other_parameters_or_settings_are_not_taken_from_the_package():
    assert shipped.find_shipped(InchwormBodyParams(n_cells=6), shipped.inchworm_settings(3000)) is None
    assert shipped.find_shipped(InchwormBodyParams(), shipped.inchworm_settings(3000, symmetric=False)) is None
    assert shipped.find_shipped(InchwormBodyParams(), shipped.inchworm_settings(3000, radius_edge=1.2)) is None
    assert shipped.find_shipped(InchwormBodyParams(), shipped.inchworm_settings(3000)) is not None


def test_a_tampered_file_raises(package_copy):
    path = package_copy / "inchworm_3000.vtu"
    points, tets, regions = read_vtu(path)
    points = points.copy()
    points[17, 0] += 1e-9  # one coordinate, one nanometre
    meshio.write(path, meshio.Mesh(points, [("tetra", tets)], cell_data={"region": [regions]}), binary=True)
    with pytest.raises(MeshError, match=r"inchworm_3000.vtu is corrupted: content sha256 .* differs"):
        make_inchworm_mesh(target_tets=3000)


def test_a_truncated_file_raises(package_copy):
    path = package_copy / "inchworm_3000.vtu"
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(MeshError, match="inchworm_3000.vtu is missing or unreadable"):
        make_inchworm_mesh(target_tets=3000)


def test_regenerating_a_shipped_size_with_another_mesher_warns(different_mesher, monkeypatch):
    info = json.loads((shipped.DATA_DIR / "inchworm_3000.json").read_text())
    monkeypatch.setattr(shipped, "mesher_versions", lambda: {**info["versions"], "tetgen": "99.0"})
    with pytest.warns(shipped.ShippedMeshWarning) as caught:
        mesh = make_inchworm_mesh(target_tets=3000, shipped=False, cache=False)
    message = next(str(w.message) for w in caught if issubclass(w.category, shipped.ShippedMeshWarning))
    assert mesh.n_tets != info["n_tets"]
    assert f"{mesh.n_tets} tets" in message and f"vs {info['n_tets']}" in message
    assert info["sha256"][:12] in message and shipped.mesh_hash(mesh)[:12] in message
    assert f"tetgen {info['versions']['tetgen']} -> 99.0" in message


def test_regenerating_warns_exactly_when_the_mesh_differs(recwarn):
    # with the versions that made the files nothing is said; with others, a warning iff it differs
    mesh = make_inchworm_mesh(target_tets=600, shipped=False, cache=False)
    info = shipped.find_shipped(InchwormBodyParams(), shipped.inchworm_settings(600))
    differs = shipped.mesh_hash(mesh) != info["sha256"]
    warned = [w for w in recwarn if issubclass(w.category, shipped.ShippedMeshWarning)]
    assert bool(warned) == differs
    if shipped.mesher_versions() == info["versions"]:
        assert not differs, "the installed mesher is the one that made the file but does not reproduce it"


def test_check_mode_reports_the_difference_and_writes_nothing(package_copy, different_mesher, capsys):
    before = {p.name: p.read_bytes() for p in package_copy.iterdir()}
    with pytest.warns(shipped.ShippedMeshWarning, match="differs from the shipped inchworm_600.vtu"):
        assert rebuild.main(["--check", "--targets", "600"]) == 1
    assert "inchworm_600" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in package_copy.iterdir()} == before


def test_regenerate_mode_rewrites_the_file_and_its_provenance(package_copy, different_mesher):
    old = json.loads((package_copy / "inchworm_600.json").read_text())
    with pytest.warns(shipped.ShippedMeshWarning):
        assert rebuild.regenerate([600], write=True, out=lambda *a: None) == 1
    new = json.loads((package_copy / "inchworm_600.json").read_text())
    assert new["sha256"] != old["sha256"] and new["versions"] == shipped.mesher_versions()
    mesh = make_inchworm_mesh(target_tets=600)
    assert mesh.n_tets == new["n_tets"] and shipped.mesh_hash(mesh) == new["sha256"]
