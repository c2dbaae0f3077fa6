"""Simulation state and control as values (Warp/Newton's ``State`` and ``Control``).

:class:`SimState` is everything a solve or a time step changes: vertex positions (and, where
they are not the positions minus the rest positions to the last bit, the displacements the body
iterates on), velocities, the multiplier and active flag of every constraint, and the time: the
physical state only (what
a time integrator's step strategy remembers, a stored preconditioner's matrix and the last
solutions its CG starts from, is in the integrator's checkpoint:
:class:`~softsim.solver.checkpoint.IntegratorCheckpoint`).
:class:`Control` is everything the user (or a robot's gait) sets: cable shortenings and
tensions with their control mode, fixed-region targets and switches, the gravity vector,
point-load forces. Both are frozen values
(read-only arrays) that compare **exactly** (``==`` is bit-for-bit equality of every array and
number, :func:`numpy.array_equal`), so "the restored scene equals the saved one" is a plain
comparison, and a checkpoint is complete when its state and control compare equal.

    saved = scene.state()                 # SimState
    ...                                   # solve, step, perturb
    scene.set_state(saved)
    assert scene.state() == saved

Load stepping uses one interpolation, :meth:`Control.lerp`, between the control committed by the
last converged solve and the requested one (exactly the committed control at 0 and exactly the
requested one at 1). Switches (a cable's mode, a fixed region's ``enabled``) are not ramped:
they take the requested value at every fraction.

Entries are keyed by component, by a name the scene gives it when it is added
(:meth:`Scene.key_of <softsim.scene.Scene.key_of>`): the component's ``name`` or its class name,
``"-2"``, ``"-3"``, ... appended to a name already given in that scene, e.g. ``"front_box"``,
``"Cable"``, ``"Cable-2"``. Removing a component renames no other, so a state saved before stays
a state of the remaining components. States and controls keyed the old way, by position
(``"<index>-<name>"``, :func:`component_key`), still load into a scene of the same components.
Both values convert to and from a flat dict of plain NumPy arrays (:meth:`SimState.to_arrays`,
:meth:`Control.to_arrays`) for NPZ checkpoints that load with ``allow_pickle=False``.
"""
from __future__ import annotations

import dataclasses
from types import MappingProxyType
from typing import Mapping

import numpy as np

__all__ = ["SimState", "Control", "lerp_values", "component_key", "component_name", "checkpoint_difference"]

_SEP = "__"


def component_name(component) -> str:
    """A component's own name for keys: its ``name`` or its class name (``__`` made ``_``)."""
    name = getattr(component, "name", None) or type(component).__name__
    return str(name).replace(_SEP, "_")


def component_key(index: int, component) -> str:
    """The positional key of ``component`` at ``index`` of ``scene.components``, ``"<index>-<name>"``:
    how states and controls were keyed before the scene named its components (read when loading
    such a one)."""
    return f"{int(index)}-{component_name(component)}"


def _legacy(scene, keys):
    """The map positional key -> the scene's key where ``keys`` are the positional keys of this
    scene's components, else None."""
    old = {component_key(i, c): scene.key_of(c) for i, c in enumerate(scene.components)}
    return old if keys and set(keys) <= set(old) else None


def _frozen(value, what, dtype=float) -> np.ndarray:
    a = np.array(value, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a


def frozen_memory(memory) -> MappingProxyType:
    """A solver memory as stored: str -> read-only array of numbers, bools or str (an array that
    is read-only already is shared, not copied: a memory changes by replacing its arrays)."""
    out = {}
    for name, value in dict(memory).items():
        a = np.asarray(value)
        if a.dtype.kind not in "biufU":
            raise TypeError(f"solver memory {name!r}: expected an array of numbers, bools or str, got {a.dtype}")
        if a.flags.writeable:
            a = a.copy()
            a.setflags(write=False)
        out[str(name)] = a
    return MappingProxyType(out)


def _is_switch(value) -> bool:
    return isinstance(value, (bool, np.bool_, str, np.str_))


def _value(value, what):
    """A control entry's value as stored: bool / str switches, float numbers, frozen float arrays."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (str, np.str_)):
        return str(value)
    a = np.asarray(value)
    if a.dtype.kind == "b" and a.ndim == 0:
        return bool(a)
    if a.dtype.kind in "US" and a.ndim == 0:
        return str(a)
    if a.dtype.kind not in "iuf":
        raise TypeError(f"control {what}: expected a number, an array of numbers, a bool or a str, got "
                        f"{type(value).__name__}")
    if a.ndim == 0:
        return float(a)
    return _frozen(a, what)


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and np.array_equal(a, b)
    return type(a) is type(b) and a == b


def _describe(a, b) -> str:
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape == b.shape:
        d = np.abs(np.asarray(a, float) - np.asarray(b, float))
        return f"differ by up to {np.nanmax(d):.3g}" if d.size else "differ"
    return f"{_short(a)} != {_short(b)}"


def _short(v):
    return f"array of shape {v.shape}" if isinstance(v, np.ndarray) else repr(v)


def lerp_values(committed: Mapping, requested: Mapping, fraction: float) -> dict:
    """One component's control at ``fraction`` of the way from ``committed`` to ``requested``.

    Numbers and arrays are interpolated as ``c + s (r − c)`` (exactly ``c`` at s = 0 and exactly
    ``r`` at s = 1); switches (bool, str) take the requested value. This is the only load-stepping
    ramp in softsim: :meth:`Control.lerp` and every component's ``set_load_fraction`` use it.
    """
    s = float(fraction)
    if not 0.0 <= s <= 1.0:
        raise ValueError(f"load fraction must be in [0, 1], got {fraction}")
    if set(committed) != set(requested):
        raise ValueError(f"cannot interpolate controls with different entries: {sorted(committed)} vs "
                         f"{sorted(requested)}")
    out = {}
    for name, r in requested.items():
        c = committed[name]
        if _is_switch(r) or s == 1.0:
            out[name] = r
        elif s == 0.0:
            out[name] = c
        else:
            out[name] = c + s * (np.asarray(r) - c) if isinstance(r, np.ndarray) else c + s * (r - c)
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class SimState:
    """What a solve or a time step changes, as a value.

    Parameters
    ----------
    positions : (n, 3) array
        Vertex positions, m.
    velocities : (n, 3) array or None
        Vertex velocities, m/s (None: a quasi-static scene that has no velocities).
    multipliers : mapping str -> float
        Lagrange multiplier of every constraint (a displacement-controlled cable's tension, N),
        keyed by component (see the module docstring).
    active : mapping str -> bool
        Whether each constraint was active at the last solution (same keys as ``multipliers``).
    time : float
        Simulated time, s.
    displacements : (n, 3) array or None
        The body's displacements from its rest positions, m, where they are not ``positions −
        rest`` to the last bit (None: they are). The body keeps both
        (:attr:`SoftBody.displacements <softsim.body.SoftBody.displacements>`): a solve sets the
        displacements and the positions follow as ``rest + u``, whose difference ``positions −
        rest`` has lost u's low bits; a solve that starts from the restored state starts from
        those bits, so a state restored from positions alone continues ~1e-16 m off the
        original (the floor robot's next step 1e-13 mm off). :func:`scene_state` records them
        only where they differ, so a state after ``body.positions = ...`` (and every state
        written before they were recorded) holds none and restores as positions alone.

    Notes
    -----
    ``==`` compares every array bit for bit; the value is not hashable. :meth:`replace` with new
    ``positions`` and no ``displacements`` drops the displacements (they belonged to the old
    positions).
    """

    positions: np.ndarray
    velocities: np.ndarray | None = None
    multipliers: Mapping[str, float] = dataclasses.field(default_factory=dict)
    active: Mapping[str, bool] = dataclasses.field(default_factory=dict)
    time: float = 0.0
    displacements: np.ndarray | None = None

    def __post_init__(self):
        x = _frozen(self.positions, "positions")
        if x.ndim != 2 or x.shape[1] != 3:
            raise ValueError(f"state positions must be an (n, 3) array in m, got shape {x.shape}")
        v = self.velocities
        if v is not None:
            v = _frozen(v, "velocities")
            if v.shape != x.shape:
                raise ValueError(f"state velocities must have the positions' shape {x.shape}, got {v.shape}")
        u = self.displacements
        if u is not None:
            u = _frozen(u, "displacements")
            if u.shape != x.shape:
                raise ValueError(f"state displacements must have the positions' shape {x.shape}, got {u.shape}")
        multipliers = {str(k): float(m) for k, m in dict(self.multipliers).items()}
        active = {str(k): bool(a) for k, a in dict(self.active).items()}
        if set(multipliers) != set(active):
            raise ValueError(f"state multipliers and active flags must name the same constraints: "
                             f"{sorted(multipliers)} vs {sorted(active)}")
        time = float(self.time)
        if not np.isfinite(time):
            raise ValueError(f"state time must be a finite number of seconds, got {self.time!r}")
        object.__setattr__(self, "positions", x)
        object.__setattr__(self, "velocities", v)
        object.__setattr__(self, "displacements", u)
        object.__setattr__(self, "multipliers", MappingProxyType(multipliers))
        object.__setattr__(self, "active", MappingProxyType(active))
        object.__setattr__(self, "time", time)

    __hash__ = None

    @classmethod
    def _of_owned(cls, positions, velocities, multipliers, active, time, displacements=None) -> "SimState":
        """A state of fresh arrays that nothing else references (``body.positions`` and
        ``body.displacements`` return copies): frozen in place, not copied again (a snapshot per
        solve stays one copy)."""
        positions.setflags(write=False)
        if displacements is not None:
            displacements.setflags(write=False)
        if velocities is not None:
            velocities = np.array(velocities, float)
            velocities.setflags(write=False)
        self = object.__new__(cls)
        for name, value in (("positions", positions), ("velocities", velocities), ("displacements", displacements),
                            ("multipliers", MappingProxyType(multipliers)), ("active", MappingProxyType(active)),
                            ("time", float(time))):
            object.__setattr__(self, name, value)
        return self

    def __reduce__(self):
        return (type(self), (self.positions, self.velocities, dict(self.multipliers), dict(self.active),
                             self.time, self.displacements))

    def __eq__(self, other):
        if not isinstance(other, SimState):
            return NotImplemented
        return self.difference(other) is None

    def difference(self, other: "SimState") -> str | None:
        """None if the states are equal, else a sentence naming the first difference."""
        if self.positions.shape != other.positions.shape:
            return f"positions have shapes {self.positions.shape} and {other.positions.shape}"
        if not np.array_equal(self.positions, other.positions):
            return f"positions {_describe(self.positions, other.positions)} m"
        if (self.velocities is None) != (other.velocities is None):
            return "velocities are set in one state only"
        if self.velocities is not None and not np.array_equal(self.velocities, other.velocities):
            return f"velocities {_describe(self.velocities, other.velocities)} m/s"
        if (self.displacements is None) != (other.displacements is None):
            return "displacements are recorded in one state only (the other's are its positions minus the rest)"
        if self.displacements is not None and not np.array_equal(self.displacements, other.displacements):
            return f"displacements {_describe(self.displacements, other.displacements)} m"
        if set(self.multipliers) != set(other.multipliers):
            return f"constraints differ: {sorted(self.multipliers)} vs {sorted(other.multipliers)}"
        for key, m in self.multipliers.items():
            if not (m == other.multipliers[key] or (np.isnan(m) and np.isnan(other.multipliers[key]))):
                return f"multiplier of {key}: {m!r} != {other.multipliers[key]!r}"
            if self.active[key] != other.active[key]:
                return f"active flag of {key}: {self.active[key]} != {other.active[key]}"
        if self.time != other.time:
            return f"time {self.time!r} != {other.time!r} s"
        return None

    def replace(self, **changes) -> "SimState":
        """A copy with some fields changed (new ``positions`` without ``displacements``: none
        recorded, they are the new positions minus the rest)."""
        if "positions" in changes:
            changes.setdefault("displacements", None)
        return dataclasses.replace(self, **changes)

    def to_arrays(self, prefix: str = "state__") -> dict:
        """The state as plain arrays (for ``np.savez``; loads without pickle): ``positions``,
        ``velocities`` and ``displacements`` (if set), ``time``, ``multiplier__<key>``,
        ``active__<key>`` (an integrator's checkpoint adds its strategy's memory as
        ``solver__<name>``)."""
        out = {f"{prefix}positions": np.array(self.positions), f"{prefix}time": np.array(self.time)}
        if self.velocities is not None:
            out[f"{prefix}velocities"] = np.array(self.velocities)
        if self.displacements is not None:
            out[f"{prefix}displacements"] = np.array(self.displacements)
        for key, m in self.multipliers.items():
            out[f"{prefix}multiplier{_SEP}{key}"] = np.array(m)
            out[f"{prefix}active{_SEP}{key}"] = np.array(self.active[key])
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping, prefix: str = "state__") -> "SimState":
        """Inverse of :meth:`to_arrays` (other keys are ignored: a solver memory ``solver__*``
        is the integrator checkpoint's, :class:`~softsim.solver.checkpoint.IntegratorCheckpoint`).
        Arrays without ``displacements`` (all those written before they were recorded) give a
        state without them: it restores as its positions alone, as it did then."""
        if f"{prefix}positions" not in arrays:
            raise KeyError(f"no simulation state in the arrays (no {prefix}positions)")
        multipliers, active = {}, {}
        for name, a in arrays.items():
            if name.startswith(f"{prefix}multiplier{_SEP}"):
                multipliers[name[len(f"{prefix}multiplier{_SEP}"):]] = float(a)
            elif name.startswith(f"{prefix}active{_SEP}"):
                active[name[len(f"{prefix}active{_SEP}"):]] = bool(a)
        return cls(np.asarray(arrays[f"{prefix}positions"], float),
                   None if f"{prefix}velocities" not in arrays else np.asarray(arrays[f"{prefix}velocities"], float),
                   multipliers, active, float(arrays.get(f"{prefix}time", 0.0)),
                   None if f"{prefix}displacements" not in arrays else np.asarray(arrays[f"{prefix}displacements"], float))


@dataclasses.dataclass(frozen=True, eq=False)
class Control:
    """Every actuation of a scene, as a value: ``values[key][name]`` for each component that has
    settings (see the module docstring for the keys). The entries are

    - gravity: ``acceleration`` (3,) m/s²;
    - point load: ``force`` (k, 3) N;
    - fixed region: ``enabled`` (bool), ``targets`` (k, 3) m;
    - cable: ``mode`` ("displacement" or "force") and ``shortening`` m or ``tension`` N (the
      setting of that mode).

    ``==`` compares every array bit for bit; ``control[key]`` is one component's mapping.
    """

    values: Mapping[str, Mapping[str, object]] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        values = {str(k): MappingProxyType({str(n): _value(v, f"{k}.{n}") for n, v in dict(entry).items()})
                  for k, entry in dict(self.values).items()}
        object.__setattr__(self, "values", MappingProxyType(values))

    __hash__ = None

    def __reduce__(self):
        return (type(self), ({k: dict(v) for k, v in self.values.items()},))

    def __getitem__(self, key) -> Mapping:
        return self.values[key]

    def __iter__(self):
        return iter(self.values)

    def keys(self):
        return self.values.keys()

    def __eq__(self, other):
        if not isinstance(other, Control):
            return NotImplemented
        return self.difference(other) is None

    def difference(self, other: "Control") -> str | None:
        """None if the controls are equal, else a sentence naming the first difference."""
        if set(self.values) != set(other.values):
            return f"components differ: {sorted(self.values)} vs {sorted(other.values)}"
        for key, entry in self.values.items():
            theirs = other.values[key]
            if set(entry) != set(theirs):
                return f"{key}: settings {sorted(entry)} vs {sorted(theirs)}"
            for name, v in entry.items():
                if not _same(v, theirs[name]):
                    return f"{key} {name}: {_describe(v, theirs[name])}"
        return None

    @staticmethod
    def lerp(committed: "Control", requested: "Control", fraction: float) -> "Control":
        """The control at ``fraction`` in [0, 1] of the way from ``committed`` to ``requested``
        (load stepping): :func:`lerp_values` for every component. Exactly ``committed`` at 0 and
        exactly ``requested`` at 1."""
        if set(committed.values) != set(requested.values):
            raise ValueError(f"cannot interpolate controls of different components: {sorted(committed.values)} "
                             f"vs {sorted(requested.values)}")
        return Control({k: lerp_values(committed.values[k], r, fraction) for k, r in requested.values.items()})

    def to_arrays(self, prefix: str = "control__") -> dict:
        """The control as plain arrays: ``<prefix><key>__<name>`` (switches as 0-d bool / str arrays)."""
        return {f"{prefix}{key}{_SEP}{name}": np.array(v) for key, entry in self.values.items()
                for name, v in entry.items()}

    @classmethod
    def from_arrays(cls, arrays: Mapping, prefix: str = "control__") -> "Control":
        """Inverse of :meth:`to_arrays` (other keys are ignored)."""
        values: dict = {}
        for name, a in arrays.items():
            if name.startswith(prefix):
                key, _, setting = name[len(prefix):].rpartition(_SEP)
                if not key:
                    raise ValueError(f"malformed control entry {name!r} (expected {prefix}<component>__<setting>)")
                values.setdefault(key, {})[setting] = a
        return cls(values)


def checkpoint_difference(saved: Mapping, restored: Mapping) -> str | None:
    """Compare two checkpoints (dicts of arrays, e.g. a robot's ``get_checkpoint()``): None if they
    are equal, else a sentence naming the first difference. A :class:`SimState` (``state__*``)
    and a :class:`Control` (``control__*``) in them are decoded and compared as values; every other
    array is compared bit for bit."""
    if set(saved) != set(restored):
        return f"the checkpoints hold different entries: {sorted(set(saved) ^ set(restored))}"
    for prefix, kind in (("state__", SimState), ("control__", Control)):
        if any(k.startswith(prefix) for k in saved):
            difference = kind.from_arrays(saved, prefix).difference(kind.from_arrays(restored, prefix))
            if difference:
                return f"{kind.__name__}: {difference}"
    for key, a in saved.items():
        if key.startswith(("state__", "control__")) and not key.startswith(f"state__solver{_SEP}"):
            continue   # decoded above (a solver memory, an integrator checkpoint's, is compared here)
        b = restored[key]
        if np.shape(a) != np.shape(b) or not np.array_equal(a, b):
            return f"{key}: {_describe(np.asarray(a), np.asarray(b))}"
    return None


# ---------------------------------------------------------------------------------------------
# the scene side (Scene.state / set_state / control / set_control delegate here)
def scene_state(scene) -> SimState:
    """The :class:`SimState` of ``scene``: positions (and the body's displacements where they
    are not ``positions − rest`` to the last bit), velocities, constraint multipliers and the
    time (the physical state)."""
    multipliers, active = {}, {}
    for c in scene.components:
        s = c.solver_state()
        if s is not None:
            key = scene.key_of(c)
            multipliers[key], active[key] = float(s[0]), bool(s[1])
    body = scene.body
    positions, displacements = body.positions, body.displacements
    if np.array_equal(displacements, positions - body.rest_positions):
        displacements = None        # implied by the positions: restoring them restores these bits
    return SimState._of_owned(positions, getattr(scene, "velocities", None), multipliers, active,
                              getattr(scene, "time", 0.0), displacements)


def set_scene_state(scene, state: SimState):
    """Put ``state`` into ``scene`` (positions and displacements, velocities, multipliers and
    active flags, time). A state with displacements puts both back bit for bit
    (:meth:`SoftBody.set_positions_and_displacements <softsim.body.SoftBody.set_positions_and_displacements>`);
    one without sets the positions (the displacements become ``positions − rest``).

    Raises
    ------
    ValueError
        For a state of another scene (vertex count, constraints), or whose displacements are not
        its positions minus the body's rest positions (beyond rounding: a state edited by hand).
    """
    if not isinstance(state, SimState):
        raise TypeError(f"expected a SimState, got {type(state).__name__}")
    n = scene.body.n_vertices
    if state.positions.shape != (n, 3):
        raise ValueError(f"the state has {state.positions.shape[0]} vertices, the scene's body {n}")
    parts = {scene.key_of(c): c for c in scene.components if c.solver_state() is not None}
    legacy = None if set(parts) == set(state.multipliers) else _legacy(scene, state.multipliers)
    if legacy is not None:   # keyed by position (a checkpoint written before the scene named them)
        state = state.replace(multipliers={legacy[k]: m for k, m in state.multipliers.items()},
                              active={legacy[k]: a for k, a in state.active.items()})
    if set(parts) != set(state.multipliers):
        raise ValueError(f"the state's constraints {sorted(state.multipliers)} do not match the scene's "
                         f"{sorted(parts)}")
    if state.displacements is None:
        scene.body.positions = state.positions
    else:
        scene.body.set_positions_and_displacements(state.positions, state.displacements)
    scene.velocities = None if state.velocities is None else np.array(state.velocities)
    scene.time = state.time
    for key, c in parts.items():
        c.set_solver_state((state.multipliers[key], state.active[key]))


def _controlled(scene, which):
    out = {}
    for c in scene.components:
        values = c.control_values(which)
        if values is not None:
            out[scene.key_of(c)] = (c, values)
    return out


def scene_control(scene, which: str = "applied") -> Control:
    """The :class:`Control` of ``scene``: ``"applied"`` (what the solver uses now), ``"requested"``
    (what was asked for since the last commit) or ``"committed"`` (at the last converged solve)."""
    return Control({key: values for key, (_, values) in _controlled(scene, which).items()})


def set_scene_control(scene, control: Control, which: str = "requested"):
    """Apply ``control`` to ``scene``. ``which="requested"`` asks for it at the next solve (like
    calling each component's setter: a solve that needs load steps ramps to it from the committed
    control); ``"applied"`` changes only what the solver uses now (load stepping)."""
    if not isinstance(control, Control):
        raise TypeError(f"expected a Control, got {type(control).__name__}")
    parts = _controlled(scene, "applied")
    legacy = None if set(parts) == set(control.values) else _legacy(scene, control.values)
    if legacy is not None:   # keyed by position (a checkpoint written before the scene named them)
        control = Control({legacy[k]: v for k, v in control.values.items()})
    if set(parts) != set(control.values):
        raise ValueError(f"the control's components {sorted(control.values)} do not match the scene's "
                         f"{sorted(parts)}")
    for key, (c, _) in parts.items():
        c.set_control_values(dict(control.values[key]), which)
