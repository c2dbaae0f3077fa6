"""Sub-commands of the applications: ``collect``, ``train``, ``evaluate``, ``experiment`` (see :mod:`softsim.cli`)."""
