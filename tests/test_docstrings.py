"""The runnable ``Examples`` in the docstrings of the public API pass (doctest), so the examples
a user copies from ``help(softsim.Scene)`` work as printed. Part of the default test run."""
import doctest
import importlib
import time

import pytest

#: Modules whose docstrings carry examples: the facade, Scene, Cable, TetMesh, EmbeddedPoints.
MODULES = ["softsim", "softsim.scene", "softsim.actuators.cable", "softsim.mesh.tetmesh", "softsim.embedding",
           "softsim.constraints.motion"]


@pytest.fixture(scope="module", autouse=True)
def taichi_started():
    """Import and start Taichi first: its banner lines would otherwise be read as example output."""
    from softsim.backend import ensure_initialized
    ensure_initialized()


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run_as_printed(name):
    module = importlib.import_module(name)
    start = time.perf_counter()
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS, report=True)
    elapsed = time.perf_counter() - start
    assert result.attempted > 0, f"{name} has no docstring examples"
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed (output above)"
    print(f"{name}: {result.attempted} examples in {elapsed:.2f} s")


@pytest.mark.parametrize("name, obj", [("softsim.scene", "Scene"), ("softsim.actuators.cable", "Cable"),
                                       ("softsim.mesh.tetmesh", "TetMesh"), ("softsim.embedding", "EmbeddedPoints")])
def test_the_documented_classes_have_examples(name, obj):
    doc = getattr(importlib.import_module(name), obj).__doc__
    assert "\n    Examples\n    --------\n" in doc and ">>> " in doc.split("Examples\n    --------")[1], \
        f"{obj} has no Examples section"


def test_the_facade_exports_the_user_api():
    import softsim
    for name in ["TetMesh", "load_mesh", "SoftBody", "Material", "Scene", "FixedBox", "Cable", "Gravity",
                 "PointLoad", "ImplicitEuler", "StaticSolver", "write_vtu", "init", "EmbeddedPoints"]:
        assert name in softsim.__all__ and getattr(softsim, name) is not None, name
    from softsim.actuators import Cable
    from softsim.scene import Scene
    assert softsim.Scene is Scene and softsim.Cable is Cable
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        softsim.Nope
