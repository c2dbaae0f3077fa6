"""Deprecated alias of :mod:`softsim.apps.inchworm.shipped` (moved after softsim 0.1.0; this path goes in the next release)."""
import sys
import warnings

from softsim.apps.inchworm import shipped as _moved

warnings.warn("softsim.mesh.shipped moved to softsim.apps.inchworm.shipped; import it from there (the old path will be removed in the next release)",
              DeprecationWarning, stacklevel=2)
if __name__ == "__main__":  # ``python -m softsim.mesh.shipped --check`` still works (now softsim.apps.inchworm.rebuild)
    from softsim.apps.inchworm.rebuild import main
    sys.exit(main())
sys.modules[__name__] = _moved  # the same module object: its functions, classes and state
