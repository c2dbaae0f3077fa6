"""Robot factories by name: what ``[robot] factory`` selects.

``make_robot(settings)`` builds a robot from the plain ``[robot]`` table (``factory``,
``target_tets``, ``mode``, ``params``), so a worker process can build its own robot from
picklable settings. ``"inchworm"`` is the FEM robot of :mod:`softsim.apps.inchworm`; ``"fake"`` the analytic
stand-in of :mod:`softsim.apps.experiment.fake_robot`. Every factory returns a
:class:`softsim.apps.robot.Robot` (SI units), which the stages drive through the one mm/deg adapter
:class:`softsim.apps.robot.MmDegRobot`; a robot of your own: ``docs/recipes/robot.md``.
"""
from __future__ import annotations

import dataclasses

from ...errors import ConfigError
from ..robot import Robot, missing_methods
from .fake_robot import make_fake_robot


def make_inchworm(settings: dict):
    """Build :class:`softsim.apps.inchworm.Inchworm` from ``target_tets``, ``mode`` and ``params``."""
    from .threads import apply_taichi_thread_limit
    from ..inchworm import Inchworm, InchwormParams

    apply_taichi_thread_limit()
    overrides = dict(settings.get("params", {}))
    for key in ("target_tets", "mode"):
        if key in settings:
            overrides[key] = settings[key]
    defaults = InchwormParams()
    valid = [f.name for f in dataclasses.fields(InchwormParams)]
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        raise ConfigError(f"unknown inchworm params {unknown}; valid params: {', '.join(valid)}")
    for key, value in overrides.items():  # a TOML table for a nested dataclass field (e.g. body)
        nested = getattr(defaults, key)
        if isinstance(value, dict) and dataclasses.is_dataclass(nested):
            try:
                overrides[key] = dataclasses.replace(nested, **value)
            except TypeError as exc:
                fields = ", ".join(f.name for f in dataclasses.fields(nested))
                raise ConfigError(f"bad inchworm params.{key}: {exc}; valid keys: {fields}") from None
    try:
        params = dataclasses.replace(defaults, **overrides)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"bad inchworm params: {exc}") from None
    return Inchworm(params)


ROBOT_FACTORIES = {"inchworm": make_inchworm, "fake": make_fake_robot}
#: Memory of one worker process of each factory besides the trajectory (bytes): Python, NumPy,
#: Taichi, the mesh (used by :func:`softsim.apps.experiment.plan.estimate_collection`).
WORKER_MEMORY_BYTES = {"inchworm": 400e6, "fake": 150e6}


def make_robot(settings: dict) -> Robot:
    """A fresh robot from the ``[robot]`` settings (a plain dict).

    Raises
    ------
    ConfigError
        For an unknown ``factory``.
    TypeError
        If the factory returned something that is not a :class:`~softsim.apps.robot.Robot`
        (the message names the missing methods).
    """
    name = settings.get("factory", "inchworm")
    try:
        factory = ROBOT_FACTORIES[name]
    except KeyError:
        raise ConfigError(f"unknown robot factory {name!r}; valid factories: {', '.join(ROBOT_FACTORIES)}") from None
    robot = factory(settings)
    missing = missing_methods(robot)
    if missing:
        raise TypeError(f"robot factory {name!r} returned a {type(robot).__name__}, which is not a "
                        f"softsim.apps.robot.Robot: it has no {', '.join(missing)}")
    return robot
