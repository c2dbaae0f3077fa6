"""Applications built on the simulator core: they import :mod:`softsim` (and :mod:`learning`); the
core never imports them.

- :mod:`softsim.apps.inchworm` -- the paper's inchworm: procedural body, shipped meshes, the
  warm-start library, the :class:`~softsim.apps.inchworm.Inchworm` robot and its gait.
- :mod:`softsim.apps.robot` -- the :class:`~softsim.apps.robot.Robot` protocol the experiment's
  stages drive (reset, state, step, checkpoints; SI units) and its one mm/deg adapter.
- :mod:`softsim.apps.experiment` -- the paper's experiment (collect -> train -> evaluate -> figures
  -> report), robot-agnostic through its robot-factory registry (``"inchworm"``, the floor robots
  ``"inchworm-floor"`` and ``"inchworm-floor-friction"``, ``"fake"``).
- :mod:`softsim.apps.commands` -- the ``softsim collect / train / evaluate / experiment``
  sub-commands (found by :mod:`softsim.cli` next to the core's ``mesh`` and ``run``).
"""
