"""learning: deterministic learning of motion dynamics with RBF networks.

Works on any trajectory data (simulated or logged from a real robot). It never imports softsim.
"""
__version__ = "0.1.0"

from .errors import DataError
from .data import (CSV_COLUMNS, CSV_HEADER, Trajectory, TrajectoryCSVWriter, format_csv_row,
                   read_trajectories, read_trajectory, stack_pairs, trajectory_files,
                   wrap_degrees, write_trajectory)
from .normalization import Normalizer, fit_state_normalizer, paper_input_normalizer
from .rbf import RBFLattice
from .excitation import coverage, excitation_slice, max_activation, plot_excitation_slice
from .combination import combine_weights, trajectory_excitation
from .policy import MapTrackingPolicy, RandomPolicy, make_policy
from .deterministic import (DeterministicLearningRegressor, DLSettings, train_trajectories,
                            train_trajectory, train_trajectory_dense)
from .model import DynamicsModel, load_model, save_model
from .metrics import paper_error, physical_error, rmse, rollout_error

__all__ = [
    "DataError", "CSV_COLUMNS", "CSV_HEADER", "Trajectory", "TrajectoryCSVWriter", "format_csv_row",
    "read_trajectories", "read_trajectory", "stack_pairs", "trajectory_files", "wrap_degrees",
    "write_trajectory", "Normalizer", "fit_state_normalizer", "paper_input_normalizer",
    "RBFLattice", "coverage", "excitation_slice", "max_activation", "plot_excitation_slice",
    "combine_weights", "trajectory_excitation", "MapTrackingPolicy", "RandomPolicy", "make_policy",
    "DeterministicLearningRegressor", "DLSettings", "train_trajectories", "train_trajectory",
    "train_trajectory_dense", "DynamicsModel", "load_model", "save_model", "paper_error",
    "physical_error", "rmse", "rollout_error", "make_baselines",
]


def make_baselines(random_state: int = 0) -> dict:
    """The paper's baselines (see :mod:`learning.baselines`); imported lazily (scikit-learn)."""
    from .baselines import make_baselines as _make
    return _make(random_state)
