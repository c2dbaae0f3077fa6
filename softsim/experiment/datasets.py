"""Deprecated alias of :mod:`softsim.apps.experiment.datasets` (moved after softsim 0.1.0; this path goes in the next release)."""
import sys
import warnings

from softsim.apps.experiment import datasets as _moved

warnings.warn("softsim.experiment.datasets moved to softsim.apps.experiment.datasets; import it from there (the old path will be removed in the next release)",
              DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved  # the same module object: its functions, classes and state
