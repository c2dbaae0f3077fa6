"""Input policies by name, built from a :class:`~softsim.apps.experiment.collect.TrajectorySpec`.

Both come from :mod:`learning.policy` and are plain callables
``policy(state_mm_deg, history) -> (l1_mm, l2_mm)``, pure functions of their settings, the
current state and the history so far (a :class:`learning.data.Trajectory`), which is what makes a
resumed collection continue exactly.

``"random"``
    uniform l1, l2 in ``[input_low_mm, input_high_mm]``, seeded;
``"map-tracking"``
    the greedy excitation-filling policy of the paper (section VI-A); ``policy_options`` are
    passed to it as keyword arguments.
"""
from __future__ import annotations

import inspect

from learning import policy as lp

from ...errors import ConfigError

#: The policy names of a trajectory spec: :data:`learning.policy.POLICIES` spelt with hyphens
#: (``"map-tracking"``), as on the command line and in file names.
POLICIES = tuple(name.replace("_", "-") for name in lp.POLICIES)


def make_policy(spec):
    """The policy callable for ``spec`` (a TrajectorySpec)."""
    if spec.policy == "random":
        return lp.RandomPolicy(low_mm=spec.input_low_mm, high_mm=spec.input_high_mm, seed=spec.seed)
    if spec.policy == "map-tracking":
        cls = lp.MapTrackingPolicy
        params = inspect.signature(cls).parameters
        kwargs = {"low_mm": spec.input_low_mm, "high_mm": spec.input_high_mm}
        if "seed" in params:
            kwargs["seed"] = spec.seed
        options = dict(spec.policy_options)
        if isinstance(options.get("lattice"), dict):  # plain settings -> the lattice object
            from learning.rbf import RBFLattice
            options["lattice"] = RBFLattice(**options["lattice"])
        accepts_any = any(p.kind is p.VAR_KEYWORD for p in params.values())
        unknown = sorted(k for k in options if k not in params and not accepts_any)
        if unknown:
            valid = [k for k in params if k not in kwargs]
            raise ConfigError(f"unknown map-tracking options {unknown}; valid options: {', '.join(valid)}")
        return cls(**{**kwargs, **options})
    raise ConfigError(f"unknown policy {spec.policy!r}; valid policies: {', '.join(POLICIES)}")
