"""Meshes: the `TetMesh` type (linear or quadratic tets), import/export, tetrahedralisation, simple
shapes, quadratic meshes from linear ones."""
from .tetmesh import MeshQuality, TetMesh, signed_volumes
from .primitives import beam_mesh, box_mesh
from .tetrahedralize import TetSettings, check_surface, tetrahedralize
from .io import apply_region_map, detect_format, load_mesh, load_surface, save_mesh
from .quadratic import SnapReport, to_linear, to_quadratic

__all__ = ["TetMesh", "MeshQuality", "signed_volumes", "box_mesh", "beam_mesh",
           "TetSettings", "check_surface", "tetrahedralize",
           "apply_region_map", "detect_format", "load_mesh", "load_surface", "save_mesh",
           "to_quadratic", "to_linear", "SnapReport"]

