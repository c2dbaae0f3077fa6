"""Meshes: the `TetMesh` type, import/export, tetrahedralisation and simple shapes."""
from .tetmesh import MeshQuality, TetMesh, signed_volumes
from .primitives import beam_mesh, box_mesh
from .tetrahedralize import TetSettings, check_surface, tetrahedralize
from .io import apply_region_map, detect_format, load_mesh, load_surface, save_mesh
from .inchworm_body import (InchwormBodyParams, cable_path_mm, front_box_mm, inchworm_region_labels,
                            make_inchworm_mesh, make_inchworm_surface, rear_box_mm)

__all__ = ["TetMesh", "MeshQuality", "signed_volumes", "box_mesh", "beam_mesh",
           "TetSettings", "check_surface", "tetrahedralize",
           "apply_region_map", "detect_format", "load_mesh", "load_surface", "save_mesh",
           "InchwormBodyParams", "make_inchworm_mesh", "make_inchworm_surface", "inchworm_region_labels",
           "cable_path_mm", "front_box_mm", "rear_box_mm"]
