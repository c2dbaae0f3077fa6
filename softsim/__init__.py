"""softsim: soft-robot simulation with tetrahedral finite elements in Taichi.

Units are SI inside the simulator (m, kg, s, N, Pa, rad); millimetres and degrees appear only at
the edges (CAD files, trajectory CSVs), converted in :mod:`softsim.units`.

The user API is importable from here (``from softsim import Scene, SoftBody, ...``; see
``__all__``). Meshes and errors load with the package; the names that need Taichi (bodies,
scenes, solvers, ...) load on first use, so ``import softsim`` stays light.

Examples
--------
>>> import softsim
>>> mesh = softsim.box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))   # 20 × 10 × 10 mm
>>> mesh.n_tets
12
>>> softsim.Scene.__module__, softsim.Material(1e5).model
('softsim.scene', 'stable_neo_hookean')
"""
from typing import TYPE_CHECKING

__version__ = "0.1.0"

from .backend import init
from .errors import (ActuationError, ConfigError, InvertedElementError, MeshError, SoftsimError,
                     SolverDivergedError)
from .mesh import TetMesh, beam_mesh, box_mesh
from .mesh import load_mesh, save_mesh
from .units import MM

#: Public names loaded on first access: name -> the module that defines it.
_LAZY = {
    "SoftBody": "softsim.body",
    "Material": "softsim.material",
    "Scene": "softsim.scene",
    "FixedBox": "softsim.constraints", "FixedRegion": "softsim.constraints",
    "SymmetryPlane": "softsim.constraints", "RestShapeSprings": "softsim.constraints",
    "Gravity": "softsim.forces", "PointLoad": "softsim.forces",
    "Cable": "softsim.actuators", "PressureCavity": "softsim.actuators",
    "EmbeddedPoints": "softsim.embedding",
    "SimState": "softsim.state", "Control": "softsim.state",
    "StaticSolver": "softsim.solver", "ImplicitEuler": "softsim.solver", "SolveResult": "softsim.solver",
    "make_linear_solver": "softsim.solver",
    "write_vtu": "softsim.io", "VTUSeries": "softsim.io",
    "Contact": "softsim.contact", "Friction": "softsim.contact", "Plane": "softsim.contact", "MeshObstacle": "softsim.contact",
}

if TYPE_CHECKING:  # the same names, for type checkers and the import-rule test (tests/test_layering.py)
    from .actuators import Cable, PressureCavity
    from .body import SoftBody
    from .contact import Contact, Friction, MeshObstacle, Plane
    from .constraints import FixedBox, FixedRegion, RestShapeSprings, SymmetryPlane
    from .embedding import EmbeddedPoints
    from .forces import Gravity, PointLoad
    from .io import VTUSeries, write_vtu
    from .material import Material
    from .scene import Scene
    from .state import Control, SimState
    from .solver import ImplicitEuler, SolveResult, StaticSolver, make_linear_solver

__all__ = ["init",
           "TetMesh", "box_mesh", "beam_mesh", "load_mesh", "save_mesh",
           "SoftBody", "Material", "Scene", "FixedBox", "FixedRegion", "SymmetryPlane", "RestShapeSprings", "Gravity", "PointLoad", "Cable", "PressureCavity",
           "EmbeddedPoints", "SimState", "Control", "StaticSolver", "ImplicitEuler", "SolveResult", "make_linear_solver",
           "write_vtu", "VTUSeries", "MM", "Contact", "Friction", "Plane", "MeshObstacle",
           "SoftsimError", "MeshError", "SolverDivergedError", "InvertedElementError", "ActuationError",
           "ConfigError"]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'softsim' has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
