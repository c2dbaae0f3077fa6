"""Sub-commands of the ``softsim`` command line, one module each (see :mod:`softsim.cli`)."""
