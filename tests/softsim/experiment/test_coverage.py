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
