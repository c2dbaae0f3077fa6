"""Atomic writes honour the umask (0o666 & ~umask, like open()), for every file the project writes."""
import os
import stat

import numpy as np
import pytest

from softsim.io.atomic import atomic_write, atomic_writer, current_umask, default_file_mode


@pytest.fixture(params=[0o022, 0o002, 0o077])
def umask(request):
    old = os.umask(request.param)
    yield request.param
    os.umask(old)


def _mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


def test_current_umask_is_read_without_changing_it(umask):
    assert current_umask() == umask
    assert os.umask(umask) == umask  # unchanged
    assert default_file_mode() == 0o666 & ~umask


def test_atomic_write_gives_the_mode_of_open(tmp_path, umask):
    atomic_write(tmp_path / "a.bin", b"data")
    with open(tmp_path / "b.bin", "wb") as fh:
        fh.write(b"data")
    assert _mode(tmp_path / "a.bin") == _mode(tmp_path / "b.bin") == 0o666 & ~umask
    assert (tmp_path / "a.bin").read_bytes() == b"data"


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    atomic_write(tmp_path / "f.txt", "old")
    with pytest.raises(RuntimeError):
        with atomic_writer(tmp_path / "f.txt") as fh:
            fh.write(b"half")
            raise RuntimeError("interrupted")
    assert (tmp_path / "f.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]


def test_model_data_and_mesh_cache_files_honour_the_umask(tmp_path, umask):
    from learning.data import Trajectory, write_trajectory
    from learning.model import DynamicsModel
    from learning.rbf import RBFLattice
    from softsim.apps.experiment.collect import TrajectorySpec, collect_trajectory
    from softsim.mesh import cache
    from softsim.mesh.tetmesh import TetMesh

    expected = 0o666 & ~umask
    lattice = RBFLattice(low=-1.0, high=1.0, spacing=1.0)
    DynamicsModel(lattice, np.zeros((lattice.n_nodes, 3))).save(tmp_path / "model.npz")
    write_trajectory(Trajectory(np.zeros((3, 2)), np.zeros((4, 3))), tmp_path / "traj.csv")
    spec = TrajectorySpec(name="traj", policy="random", steps=12, seed=1, robot={"factory": "fake"}, chunk_steps=5)
    collect_trajectory(spec, tmp_path / "collected", progress=False)
    mesh = TetMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) * 1e-2, np.array([[0, 1, 2, 3]]))
    cached = cache.store("k" * 16, mesh, tmp_path / "cache")
    files = [tmp_path / "model.npz", tmp_path / "traj.csv", tmp_path / "traj.json", cached,
             *sorted((tmp_path / "collected").iterdir())]
    assert len(files) == 6
    assert {str(f.name): oct(_mode(f)) for f in files} == {str(f.name): oct(expected) for f in files}
