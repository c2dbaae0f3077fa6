"""The collection's JSON sidecars and the experiment report say which mesh the robot ran on."""
import json

from softsim.apps.experiment.collect import TrajectorySpec, collect_trajectory
from softsim.apps.experiment.report import _mesh_text
from softsim.apps.inchworm import shipped


def test_sidecar_and_report_name_the_shipped_mesh(tmp_path):
    spec = TrajectorySpec("worm", "random", steps=2, seed=1,
                          robot={"factory": "inchworm", "target_tets": 600, "mode": "quasi-static",
                                 "params": {"warm_start": False}})
    collect_trajectory(spec, tmp_path / "data" / "train", progress=False)
    mesh = json.loads((tmp_path / "data" / "train" / "worm.json").read_text())["mesh"]
    info = json.loads((shipped.DATA_DIR / "inchworm_600.json").read_text())
    assert mesh["source"] == "shipped" and mesh["file"] == "inchworm_600.vtu"
    assert mesh["sha256"] == info["sha256"] and mesh["n_tets"] == info["n_tets"]
    text = _mesh_text(tmp_path)
    assert "`inchworm_600.vtu` (shipped" in text and f"{info['n_tets']:,} tets" in text
    assert info["sha256"][:12] in text


def test_the_fake_robot_has_no_mesh_field(tmp_path):
    spec = TrajectorySpec("fake", "random", steps=2, seed=1, robot={"factory": "fake", "params": {}})
    collect_trajectory(spec, tmp_path / "data" / "train", progress=False)
    assert "mesh" not in json.loads((tmp_path / "data" / "train" / "fake.json").read_text())
    assert _mesh_text(tmp_path) == ""


def test_pool_workers_start_from_the_shipped_mesh_and_library(tmp_path, monkeypatch):
    """A worker of the collection's process pool, with an empty cache, neither meshes nor solves
    the warm-start library: both come from the package."""
    from softsim.apps.experiment.collect import collect_many
    from softsim.apps.experiment.executors import make_executor

    cache = tmp_path / "cache"
    monkeypatch.setenv("SOFTSIM_CACHE_DIR", str(cache))  # inherited by the workers
    spec = TrajectorySpec("worm", "random", steps=1, seed=1, robot={"factory": "inchworm"})
    executor = make_executor(workers=1)
    try:
        collect_many([spec], tmp_path / "data", executor=executor, progress=False)
    finally:
        executor.shutdown()
    assert json.loads((tmp_path / "data" / "worm.json").read_text())["mesh"]["file"] == "inchworm_3000.vtu"
    assert not cache.exists() or not list(cache.rglob("*.npz")), "the worker built and cached something"
