"""learning: deterministic learning of motion dynamics with RBF networks.

Works on any trajectory data (simulated or logged from a real robot). It never imports softsim.
"""
__version__ = "0.1.0"

import importlib

# Public names, imported lazily (PEP 562) so that ``import learning.errors`` stays cheap.
_EXPORTS = {
    "errors": ["DataError", "LatticeSizeError"],
    "data": ["CSV_COLUMNS", "CSV_HEADER", "Trajectory", "TrajectoryCSVWriter", "format_csv_row",
             "read_trajectories", "read_trajectory", "stack_pairs", "trajectory_files",
             "wrap_degrees", "write_trajectory"],
    "normalization": ["Normalizer", "fit_state_normalizer", "paper_input_normalizer"],
    "rbf": ["RBFLattice"],
    "excitation": ["coverage", "excitation_slice", "max_activation", "plot_excitation_slice"],
    "combination": ["combine_weights", "trajectory_excitation"],
    "policy": ["MapTrackingPolicy", "RandomPolicy", "make_policy"],
    "deterministic": ["DeterministicLearningRegressor", "DLSettings", "train_trajectories",
                      "train_trajectory", "train_trajectory_dense"],
    "recursive": ["RecursiveLeastSquares", "RLSDeterministicRegressor", "RLSDeterministicRegressorCV",
                  "combine_information", "rls_covariance"],
    "model": ["DynamicsModel", "load_model", "save_model"],
    "metrics": ["paper_error", "physical_error", "rmse", "rollout_error"],
    "baselines": ["BASELINE_NAMES", "make_baselines"],
    "planning": ["ClosedLoopResult", "PlannedStep", "ReferencePath", "RigidStepTable", "SamplingPlanner",
                 "StepModel", "body_increments", "candidate_inputs", "circle_path", "compose",
                 "distance_to_curve", "increment_step_model", "lattice_increment_model", "line_path",
                 "polyline_path", "read_points_csv", "run_closed_loop", "tracking_errors"],
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
