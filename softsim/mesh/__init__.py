"""Meshes: the `TetMesh` type, import/export, tetrahedralisation and simple shapes."""
from .tetmesh import MeshQuality, TetMesh, signed_volumes
from .primitives import beam_mesh, box_mesh

__all__ = ["TetMesh", "MeshQuality", "signed_volumes", "box_mesh", "beam_mesh"]
