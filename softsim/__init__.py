"""softsim: soft-robot simulation with tetrahedral finite elements in Taichi.

Units are SI inside the simulator (m, kg, s, N, Pa, rad); millimetres and degrees appear only at
the edges (CAD files, trajectory CSVs), converted in :mod:`softsim.units`.
"""
__version__ = "0.1.0"

from .backend import init
from .errors import (ActuationError, ConfigError, InvertedElementError, MeshError, SoftsimError,
                     SolverDivergedError)
from .mesh import TetMesh, beam_mesh, box_mesh
from .mesh import load_mesh, save_mesh

__all__ = ["init", "TetMesh", "box_mesh", "beam_mesh", "load_mesh", "save_mesh", "SoftsimError", "MeshError",
           "SolverDivergedError", "InvertedElementError", "ActuationError", "ConfigError"]
