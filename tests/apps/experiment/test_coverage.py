"""Coverage curves: incremental per-step coverage equals the batch coverage of each head."""
import numpy as np
from learning.excitation import coverage, max_activation
from learning.normalization import paper_input_normalizer
from learning.policy import RandomPolicy
from learning.rbf import RBFLattice

from softsim.apps.experiment.coverage import coverage_curve, drive
from softsim.apps.experiment.fake_robot import FakeInchworm


def test_coverage_curve_equals_the_coverage_of_each_head_of_the_trajectory():
    lattice = RBFLattice(spacing=0.3)
    traj = drive(FakeInchworm(), RandomPolicy(seed=3), 120)
    norm = paper_input_normalizer()
    curve = coverage_curve(traj, lattice, norm, 0.5, [0, 1, 30, 77, 120, 500])
    assert curve["steps"] == [0, 1, 30, 77, 120, 120]
    for k, sl, wh in zip(curve["steps"], curve["slice"], curve["whole"]):
        Z, _ = traj.head(k).pairs()
        kj = max_activation(lattice, norm.transform(Z)) if k else np.zeros(lattice.n_nodes)
        expected = coverage(kj, 0.5, lattice)
        assert (sl, wh) == (expected["slice"], expected["whole"])


def test_a_recorded_study_equals_the_in_memory_one_and_a_rerun_reads_its_files_back(tmp_path, monkeypatch):
    from learning.policy import make_policy

    from softsim.apps.experiment import coverage as cov

    lattice, robot = RBFLattice(spacing=0.3), {"factory": "fake", "params": {}}
    in_memory = cov.coverage_study({"random": lambda s: make_policy("random", seed=s),
                                    "map-tracking": lambda s: make_policy("map_tracking", seed=s)},
                                   [1, 2], 50, robot, lattice, 0.5)
    specs = {"random": ("random", {}), "map-tracking": ("map-tracking", {})}
    recorded = cov.recorded_coverage_study(specs, [1, 2], 50, robot, lattice, 0.5, tmp_path, progress=False)
    for label in specs:
        assert recorded[label]["slice"] == in_memory[label]["slice"]
        assert recorded[label]["whole"] == in_memory[label]["whole"]
        assert recorded[label]["stopped_early"] == [None, None]
    assert sorted(p.name for p in tmp_path.glob("*.csv")) == [
        "map-tracking_seed1_50.csv", "map-tracking_seed2_50.csv", "random_seed1_50.csv", "random_seed2_50.csv"]

    def no_robot(settings):
        raise AssertionError("a finished trajectory was simulated again")
    monkeypatch.setattr("softsim.apps.experiment.collect.make_robot", no_robot)
    again = cov.recorded_coverage_study(specs, [1, 2], 50, robot, lattice, 0.5, tmp_path, progress=False)
    assert again["map-tracking"]["slice"] == recorded["map-tracking"]["slice"]
