"""The paper's experiment end to end: collect -> train -> evaluate -> figures -> report.

Modules: :mod:`.config` (TOML settings), :mod:`.plan` (which trajectories, which seeds),
:mod:`.collect` (resumable incremental collection), :mod:`.executors` (local pool or Dask),
:mod:`.train`, :mod:`.evaluate`, :mod:`.figures`, :mod:`.report`, :mod:`.pipeline`
(:func:`run_experiment`).
"""
from .collect import CollectionError, CollectionResult, TrajectorySpec, collect_many, collect_trajectory
from .config import ExperimentConfig, load_config, parse_config
from .executors import make_executor

__all__ = ["TrajectorySpec", "CollectionResult", "CollectionError", "collect_trajectory", "collect_many",
           "ExperimentConfig", "load_config", "parse_config", "make_executor"]
