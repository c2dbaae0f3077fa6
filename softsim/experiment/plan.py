"""Which trajectories an experiment collects, with which seeds: the plan derived from a config.

Seeds are derived from ``[experiment] seed`` = s so that every trajectory has its own stream
and adding trajectories never changes the existing ones:

========================  ====================  =================
trajectory                name                  seed
========================  ====================  =================
i-th random training      ``train-random-i``    s + i       (i = 1, 2, ...)
i-th map-tracking train.  ``train-map-i``       s + 100 + i
j-th test (random input)  ``test-j``            s + 1000 + j
========================  ====================  =================
"""
from __future__ import annotations

from .collect import TrajectorySpec
from .config import ExperimentConfig


def robot_settings(config: ExperimentConfig) -> dict:
    """The ``[robot]`` table as the plain dict the robot factories take."""
    r = config.robot
    return {"factory": r.factory, "target_tets": r.target_tets, "mode": r.mode, "params": dict(r.params)}


def lattice_settings(config: ExperimentConfig) -> dict:
    """Keyword arguments of :class:`learning.rbf.RBFLattice` from ``[learning]``."""
    le = config.learning
    return {"low": le.lattice_low, "high": le.lattice_high, "spacing": le.lattice_spacing,
            "width": le.eta if le.eta > 0 else None}


def coverage_lattice_settings(config: ExperimentConfig) -> dict:
    """The lattice of the excitation maps and of the map-tracking policy (``coverage_lattice_spacing``)."""
    le = config.learning
    return {"low": le.lattice_low, "high": le.lattice_high, "spacing": le.coverage_lattice_spacing, "width": None}


def coverage_lattice(config: ExperimentConfig):
    """:class:`learning.rbf.RBFLattice` of :func:`coverage_lattice_settings`."""
    from learning.rbf import RBFLattice

    return RBFLattice(**coverage_lattice_settings(config))


def trajectory_plan(config: ExperimentConfig) -> dict:
    """``{"train": [TrajectorySpec, ...], "test": [TrajectorySpec, ...]}`` for ``config``."""
    c, seed = config.collection, config.experiment.seed
    common = dict(start_pose=tuple(c.start_pose), input_low_mm=c.input_low_mm, input_high_mm=c.input_high_mm,
                  robot=robot_settings(config), chunk_steps=c.chunk_steps, on_failure=c.on_failure)
    map_options = {"lattice": coverage_lattice_settings(config), **c.map_tracking}
    train = [TrajectorySpec(f"train-random-{i}", "random", c.train_steps, seed + i, **common)
             for i in range(1, c.train_random + 1)]
    train += [TrajectorySpec(f"train-map-{i}", "map-tracking", c.train_steps, seed + 100 + i,
                             policy_options=map_options, **common)
              for i in range(1, c.train_map_tracking + 1)]
    test = [TrajectorySpec(f"test-{j}", "random", steps, seed + 1000 + j, **common)
            for j, steps in enumerate(c.test_steps, start=1)]
    return {"train": train, "test": test}
