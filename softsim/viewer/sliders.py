"""How a scene script declares live actuator sliders for ``softsim run SCRIPT --view``.

A scene module that defines ``VIEW = LiveScene(...)`` is run live: ``softsim run --view`` builds
the scene with ``VIEW.build()``, shows a slider per :class:`ActuatorSlider`, and between steps
reads the sliders and applies the settings that changed; each step is a static solve (``dt``
None: solved again only when a slider moved) or one implicit-Euler step of ``dt`` s::

    from softsim.viewer import ActuatorSlider, LiveScene

    VIEW = LiveScene(build=lambda: build_scene()[0],
                     sliders=[ActuatorSlider("cable", "shortening", 0.0, 0.020)])

Settings and their units (SI): a :class:`~softsim.actuators.Cable`'s ``shortening`` (m) or
``tension`` (N); a :class:`~softsim.actuators.PressureCavity`'s ``pressure`` (Pa) or
``volume_growth`` (m³). Nothing here imports viser.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: setting -> (unit shown on the slider, SI value × factor = shown value)
DISPLAY = {"shortening": ("mm", 1e3), "tension": ("N", 1.0), "pressure": ("kPa", 1e-3),
           "volume_growth": ("mm³", 1e9), "stroke": ("mm", 1e3), "force": ("N", 1.0)}


@dataclass(frozen=True)
class ActuatorSlider:
    """One slider: actuator ``actuator`` (its key in the scene, :meth:`Scene.key_of`), its
    ``setting`` (``set_<setting>(value)`` is called), over [``low``, ``high``] in SI units,
    starting at ``initial`` (default ``low``), in ``steps`` steps."""

    actuator: str
    setting: str
    low: float
    high: float
    initial: float | None = None
    steps: int = 100

    def __post_init__(self):
        if self.setting not in DISPLAY:
            raise ValueError(f"slider {self.actuator!r}: unknown setting {self.setting!r}; expected one of "
                             f"{sorted(DISPLAY)}")
        if not (np.isfinite(self.low) and np.isfinite(self.high) and self.low < self.high):
            raise ValueError(f"slider {self.actuator!r}.{self.setting}: needs finite low < high, got "
                             f"{self.low!r}, {self.high!r}")
        if self.initial is not None and not self.low <= self.initial <= self.high:
            raise ValueError(f"slider {self.actuator!r}.{self.setting}: initial {self.initial!r} is outside "
                             f"[{self.low!r}, {self.high!r}]")
        if int(self.steps) < 1:
            raise ValueError(f"slider {self.actuator!r}.{self.setting}: steps must be >= 1, got {self.steps!r}")

    @property
    def start(self) -> float:
        return self.low if self.initial is None else float(self.initial)

    @property
    def label(self) -> str:
        return f"{self.actuator} {self.setting.replace('_', ' ')} ({DISPLAY[self.setting][0]})"

    def shown(self, value: float) -> float:
        """The value as the slider shows it (mm, kPa, ...)."""
        return float(value) * DISPLAY[self.setting][1]

    def si(self, shown: float) -> float:
        """The SI value of a shown slider value, clipped to [low, high]."""
        return float(np.clip(float(shown) / DISPLAY[self.setting][1], self.low, self.high))

    def bind(self, scene):
        """The ``set_<setting>`` method of this slider's actuator in ``scene``; a clear error when
        the scene has no such component or it has no such setting."""
        keys = {scene.key_of(c): c for c in scene.components}
        if self.actuator not in keys:
            raise ValueError(f"slider: the scene has no component {self.actuator!r}; it has {sorted(keys)}")
        method = getattr(keys[self.actuator], f"set_{self.setting}", None)
        if not callable(method):
            raise ValueError(f"slider: {type(keys[self.actuator]).__name__} {self.actuator!r} has no setting "
                             f"{self.setting!r} (no set_{self.setting} method)")
        return method


@dataclass
class LiveScene:
    """A scene script's live declaration (module attribute ``VIEW``).

    Attributes
    ----------
    build : callable
        ``build() -> Scene``.
    sliders : sequence of ActuatorSlider
    dt : float or None
        None: a static scene (a solve when a slider moves); else the implicit-Euler step, s.
    integrator_options : dict
        Keyword arguments of :class:`~softsim.solver.ImplicitEuler` for a dynamic scene.
    """

    build: object
    sliders: list = field(default_factory=list)
    dt: float | None = None
    integrator_options: dict = field(default_factory=dict)

    def __post_init__(self):
        if not callable(self.build):
            raise TypeError("LiveScene.build must be a function returning the Scene")
        self.sliders = list(self.sliders)
        for s in self.sliders:
            if not isinstance(s, ActuatorSlider):
                raise TypeError(f"LiveScene.sliders must be ActuatorSlider, got {type(s).__name__}")
        seen = [(s.actuator, s.setting) for s in self.sliders]
        if len(set(seen)) != len(seen):
            raise ValueError(f"LiveScene: two sliders for the same actuator setting in {seen}")
        if self.dt is not None and not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"LiveScene.dt must be a positive time step in s or None, got {self.dt!r}")


class SliderValues:
    """The sliders' current SI values, set from the GUI thread and read by the run loop, which
    applies only those that changed since it last applied them (:meth:`apply_changed`)."""

    def __init__(self, sliders):
        self.sliders = list(sliders)
        self.values = {(s.actuator, s.setting): s.start for s in self.sliders}
        self._applied: dict = {}

    def set(self, slider: ActuatorSlider, shown_value: float):
        self.values[(slider.actuator, slider.setting)] = slider.si(shown_value)

    def apply_changed(self, scene) -> bool:
        """Call ``set_<setting>`` for every slider whose value changed; True when any did."""
        changed = False
        for s in self.sliders:
            key = (s.actuator, s.setting)
            value = self.values[key]
            if self._applied.get(key) != value:
                s.bind(scene)(value)
                self._applied[key] = value
                changed = True
        return changed
