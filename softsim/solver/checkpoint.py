"""A time integrator's checkpoint: the scene's physical state plus what the integrator's step
strategy remembers (a stored preconditioner's matrix, the last solutions its CG starts from), so
a run restored from it repeats the original bit for bit.

The physical state (:class:`~softsim.state.SimState`) holds no solver cache; the strategy's
memory is the integrator's. As arrays (NPZ, loads without pickle) the memory is written as
``<prefix>solver__<name>`` next to the state's ``<prefix>*`` entries: the keys a state carried
when the memory was part of it, so checkpoint files of either form load.
"""
from __future__ import annotations

import dataclasses
from typing import Mapping

import numpy as np

from ..state import SimState, _describe, frozen_memory

_SEP = "__"


def memory_to_arrays(memory: Mapping, prefix: str = "state__") -> dict:
    """A strategy memory as plain arrays ``<prefix>solver__<name>``."""
    return {f"{prefix}solver{_SEP}{name}": np.array(a) for name, a in dict(memory).items()}


def memory_from_arrays(arrays: Mapping, prefix: str = "state__") -> dict:
    """Inverse of :func:`memory_to_arrays` (other keys are ignored)."""
    head = f"{prefix}solver{_SEP}"
    return {name[len(head):]: a for name, a in arrays.items() if name.startswith(head)}


def memory_difference(a: Mapping, b: Mapping) -> str | None:
    """None if two memories are equal bit for bit, else a sentence naming the first difference."""
    if set(a) != set(b):
        return f"solver memories differ: {sorted(a)} vs {sorted(b)}"
    for key, x in a.items():
        y = b[key]
        if x.dtype != y.dtype or x.shape != y.shape or not np.array_equal(x, y):
            return f"solver memory {key}: {_describe(x, y) if x.dtype.kind in 'iuf' else 'differs'}"
    return None


@dataclasses.dataclass(frozen=True, eq=False)
class IntegratorCheckpoint:
    """Everything a time integrator continues from, as a value (``==`` is bit for bit).

    Parameters
    ----------
    state : SimState
        The scene's physical state (positions, velocities, multipliers, time).
    memory : mapping str -> array
        What the integrator's step strategy remembers between steps (read-only arrays; empty for
        the direct strategies).
    steps : int
        Steps taken.
    """

    state: SimState
    memory: Mapping[str, np.ndarray] = dataclasses.field(default_factory=dict)
    steps: int = 0

    def __post_init__(self):
        if not isinstance(self.state, SimState):
            raise TypeError(f"a checkpoint's state must be a SimState, got {type(self.state).__name__}")
        object.__setattr__(self, "memory", frozen_memory(self.memory))
        object.__setattr__(self, "steps", int(self.steps))

    __hash__ = None

    def __reduce__(self):
        return (type(self), (self.state, dict(self.memory), self.steps))

    def __eq__(self, other):
        if not isinstance(other, IntegratorCheckpoint):
            return NotImplemented
        return self.difference(other) is None

    def difference(self, other: "IntegratorCheckpoint") -> str | None:
        """None if the checkpoints are equal, else a sentence naming the first difference."""
        difference = self.state.difference(other.state) or memory_difference(self.memory, other.memory)
        if difference is None and self.steps != other.steps:
            difference = f"steps {self.steps} != {other.steps}"
        return difference

    def replace(self, **changes) -> "IntegratorCheckpoint":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def to_arrays(self, prefix: str = "state__", steps: bool = True) -> dict:
        """Plain arrays for ``np.savez``: the state's (:meth:`SimState.to_arrays`), the memory's
        ``<prefix>solver__<name>`` and, with ``steps``, ``<prefix>integrator_steps``."""
        out = {**self.state.to_arrays(prefix), **memory_to_arrays(self.memory, prefix)}
        if steps:
            out[f"{prefix}integrator_steps"] = np.array(self.steps)
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping, prefix: str = "state__") -> "IntegratorCheckpoint":
        """Inverse of :meth:`to_arrays`; also reads a state saved with its solver memory inside
        (the form before the memory moved to the integrator: the same keys)."""
        return cls(SimState.from_arrays(arrays, prefix), memory_from_arrays(arrays, prefix),
                   int(arrays.get(f"{prefix}integrator_steps", 0)))
