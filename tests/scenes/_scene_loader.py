"""Load a shipped scene script from ``scenes/`` as a module, as ``softsim run`` does."""
import importlib.util
from pathlib import Path

SCENES = Path(__file__).resolve().parents[2] / "scenes"


def load(name):
    """The module ``scenes/<name>.py`` (its parameters can be changed before ``run``)."""
    spec = importlib.util.spec_from_file_location(f"scene_{name}", SCENES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
