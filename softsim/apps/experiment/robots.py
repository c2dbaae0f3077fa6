"""Robot factories by name: what ``[robot] factory`` selects.

``make_robot(settings)`` builds a robot from the plain ``[robot]`` table (``factory``,
``target_tets``, ``mode``, ``params``), so a worker process can build its own robot from
picklable settings:

- ``"inchworm"``: the FEM robot of :mod:`softsim.apps.inchworm` without floor and gravity (its
  legs are two fixed boxes that set each foot down flat on an implied floor);
- ``"inchworm-floor"``: the same robot standing on the floor z = 0 with gravity, IPC contact and
  friction, its legs the paper's fixed boxes
  (:class:`~softsim.apps.inchworm.floor.FloorInchworm`, ``contact_mode="fixed-box"``);
- ``"inchworm-floor-friction"``: on the floor with friction legs instead of boxes (a foot's
  friction switches between ``mu_down`` and ``mu_up``, ``contact_mode="friction"``);
- ``"fake"``: the analytic stand-in of :mod:`softsim.apps.experiment.fake_robot`.

The floor robots take ``params`` as the inchworm does (``InchwormParams`` fields) plus a
``floor`` table of :class:`~softsim.apps.inchworm.floor.FloorParams` fields other than
``contact_mode`` (the factory's name sets it), e.g. ``params = {floor = {warm_start = true}}``.
:func:`describe_robot` says which robot a ``[robot]`` table builds (the report's record) without
building it. Every factory returns a
:class:`softsim.apps.robot.Robot` (SI units), which the stages drive through the one mm/deg adapter
:class:`softsim.apps.robot.MmDegRobot`; a robot of your own: ``docs/recipes/robot.md``.
"""
from __future__ import annotations

import dataclasses

from ...errors import ConfigError
from ..robot import Robot, missing_methods
from .fake_robot import make_fake_robot


def _inchworm_params(settings: dict, overrides: dict, also: tuple = ()):
    """:class:`~softsim.apps.inchworm.InchwormParams` from ``target_tets``, ``mode`` and the
    ``params`` overrides (``overrides``: a copy of them, consumed; ``also``: further valid keys
    the caller took out, named in the error)."""
    from ..inchworm import InchwormParams

    for key in ("target_tets", "mode"):
        if key in settings:
            overrides[key] = settings[key]
    defaults = InchwormParams()
    valid = [f.name for f in dataclasses.fields(InchwormParams)]
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        raise ConfigError(f"unknown inchworm params {unknown}; valid params: {', '.join(valid + list(also))}")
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
    return params


def make_inchworm(settings: dict):
    """Build :class:`softsim.apps.inchworm.Inchworm` from ``target_tets``, ``mode`` and ``params``."""
    from .threads import apply_taichi_thread_limit
    from ..inchworm import Inchworm

    apply_taichi_thread_limit()
    return Inchworm(_inchworm_params(settings, dict(settings.get("params", {}))))


#: The floor robots' factory names -> their ``FloorParams.contact_mode``.
FLOOR_CONTACT_MODES = {"inchworm-floor": "fixed-box", "inchworm-floor-friction": "friction"}


def _floor_settings(settings: dict):
    """``(InchwormParams, FloorParams, overrides)`` of a floor factory's ``[robot]`` table, checked;
    ``overrides``: the keyword overrides :class:`~softsim.apps.inchworm.floor.FloorInchworm`
    applies on top of the params (``hessian`` where the table sets it: the floor robot's
    default is exact Newton, ``"auto"``)."""
    from ..inchworm.floor import FloorParams

    name = settings.get("factory")
    overrides = dict(settings.get("params", {}))
    floor = overrides.pop("floor", {})
    if not isinstance(floor, dict):
        raise ConfigError(f"[robot] params.floor of {name!r} must be a table of FloorParams fields, got {floor!r}")
    if overrides.get("gravity") is False:
        raise ConfigError(f"robot factory {name!r} always has gravity (the floor carries its weight); "
                          "use factory = \"inchworm\" for the robot without gravity")
    if overrides.get("warm_start"):
        raise ConfigError(f"robot factory {name!r}: params.warm_start is the no-floor robot's library; "
                          "the floor robot's is params.floor.warm_start")
    overrides.pop("warm_start", None)
    valid = [f.name for f in dataclasses.fields(FloorParams) if f.name != "contact_mode"]
    unknown = sorted(set(floor) - set(valid))
    if unknown:
        raise ConfigError(f"unknown floor params {unknown} of robot factory {name!r}; valid floor params: "
                          f"{', '.join(valid)} (contact_mode is set by the factory: "
                          f"{', '.join(f'{k} = {v}' for k, v in FLOOR_CONTACT_MODES.items())})")
    if "lagged_phases" in floor and isinstance(floor["lagged_phases"], list):
        floor["lagged_phases"] = tuple(floor["lagged_phases"])   # TOML has lists, FloorParams tuples
    try:
        floor_params = FloorParams(contact_mode=FLOOR_CONTACT_MODES[name], **floor)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"bad floor params of robot factory {name!r}: {exc}") from None
    hessian = {"hessian": overrides["hessian"]} if "hessian" in overrides else {}
    return _inchworm_params(settings, overrides, also=("floor",)), floor_params, hessian


def make_floor_inchworm(settings: dict):
    """Build :class:`softsim.apps.inchworm.floor.FloorInchworm` (``"inchworm-floor"``: fixed
    boxes, ``"inchworm-floor-friction"``: friction legs) from ``target_tets``, ``mode`` and
    ``params`` (``InchwormParams`` fields and a ``floor`` table of ``FloorParams`` fields)."""
    from .threads import apply_taichi_thread_limit
    from ..inchworm.floor import FloorInchworm

    apply_taichi_thread_limit()
    params, floor, hessian = _floor_settings(settings)
    return FloorInchworm(params, floor=floor, **hessian)


ROBOT_FACTORIES = {"inchworm": make_inchworm, "inchworm-floor": make_floor_inchworm,
                   "inchworm-floor-friction": make_floor_inchworm, "fake": make_fake_robot}
#: Memory of one worker process of each factory besides the trajectory (bytes): Python, NumPy,
#: Taichi, the mesh (used by :func:`softsim.apps.experiment.plan.estimate_collection`); the floor
#: robots' adds ipctk and the contact's candidate sets.
WORKER_MEMORY_BYTES = {"inchworm": 400e6, "inchworm-floor": 500e6, "inchworm-floor-friction": 500e6, "fake": 150e6}
#: Wall time of a gait step relative to the ``"inchworm"`` one on the same mesh, for the reference
#: estimate of :func:`softsim.apps.experiment.plan.step_time_s` (issue 26's measurements: the
#: fixed boxes on the default mesh warm-started from the shipped floor library, where each box
#: sets its sole down flat, ``benchmarks/bench_gait.py --quick``, load ~12: 1,160 ms against
#: 534 ms without a floor; the friction legs ``bench_contact.py --quick`` on 2,076 tets, load ~4:
#: 871 ms against 47 ms; a long collection measures its own step first).
RELATIVE_STEP_TIME = {"inchworm-floor": 2.17, "inchworm-floor-friction": 18.6}


def describe_robot(settings: dict) -> dict:
    """Which robot a ``[robot]`` table builds, without building it: ``factory``, ``model`` (a
    phrase), ``floor`` (bool: standing on the floor z = 0 with IPC contact), ``contact_mode``
    (``"fixed-box"``, ``"friction"`` or None without floor), ``gravity`` (bool or None for the
    analytic robot), ``element_order`` (1, 2 or None) and ``target_tets`` (None for the analytic
    robot). The mesh a FEM robot ran on (its tets and hash) is in every trajectory's sidecar.

    Raises
    ------
    ConfigError
        As :func:`make_robot` does for the same table.
    """
    name = settings.get("factory", "inchworm")
    if name == "fake":
        return {"factory": name, "model": "analytic stand-in, no FEM", "floor": False, "contact_mode": None,
                "gravity": None, "element_order": None, "target_tets": None}
    if name == "inchworm":
        params = _inchworm_params(settings, dict(settings.get("params", {})))
        return {"factory": name, "model": "FEM inchworm without floor (fixed-box legs set each foot down flat)",
                "floor": False, "contact_mode": None, "gravity": bool(params.gravity),
                "element_order": int(params.element_order), "target_tets": int(params.target_tets)}
    if name in FLOOR_CONTACT_MODES:
        params, floor, _ = _floor_settings(settings)
        legs = "fixed-box legs" if floor.contact_mode == "fixed-box" else \
            f"friction legs (mu {floor.mu_down:g} down, {floor.mu_up:g} up)"
        return {"factory": name, "model": f"FEM inchworm on the floor z = 0 (IPC contact, friction), {legs}",
                "floor": True, "contact_mode": floor.contact_mode, "gravity": True,
                "element_order": int(params.element_order), "target_tets": int(params.target_tets)}
    return {"factory": name, "model": "a robot of your own", "floor": None, "contact_mode": None, "gravity": None,
            "element_order": None, "target_tets": settings.get("target_tets")}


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
