"""Deprecated alias of :mod:`softsim.apps.inchworm` (moved after softsim 0.1.0; this path goes in the next release).

Its sub-modules (``softsim.robot.<name>``) are deprecated aliases too.
"""
import warnings

import softsim.apps.inchworm as _moved

warnings.warn("softsim.robot moved to softsim.apps.inchworm; import it from there (the old path will be removed in the next release)",
              DeprecationWarning, stacklevel=2)
globals().update({name: value for name, value in vars(_moved).items() if not name.startswith("__")})
globals().update({name: getattr(_moved, name) for name in getattr(_moved, "__all__", [])})  # lazy exports
__all__ = list(getattr(_moved, "__all__", []))
