"""The paper's experiment end to end: collect -> train -> evaluate -> figures -> report.

Modules: :mod:`.config` (TOML settings), :mod:`.plan` (which trajectories, which seeds),
:mod:`.robots` (robot factories by name), :mod:`.policies` (input policies by name),
:mod:`.collect` (resumable incremental collection), :mod:`.executors` (local pool or Dask),
:mod:`.train`, :mod:`.evaluate`, :mod:`.figures`, :mod:`.report`, :mod:`.pipeline`
(:func:`run_experiment`).
"""
import importlib

# Public names, imported lazily (PEP 562): the command line reads the registries (.robots,
# .policies) without loading the collection and its executors.
_EXPORTS = {
    "collect": ["CollectionError", "CollectionResult", "TrajectorySpec", "collect_many", "collect_trajectory"],
    "config": ["ExperimentConfig", "load_config", "parse_config"],
    "executors": ["make_executor"],
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = ["TrajectorySpec", "CollectionResult", "CollectionError", "collect_trajectory", "collect_many",
           "ExperimentConfig", "load_config", "parse_config", "make_executor"]


def __getattr__(name):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
