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


#: Inchworm names this package exported up to 0.1.0; they live in :mod:`softsim.apps.inchworm` now.
_MOVED_TO_APP = frozenset({"InchwormBodyParams", "make_inchworm_mesh", "make_inchworm_surface",
                           "inchworm_region_labels", "cable_path_mm", "front_box_mm", "rear_box_mm"})


def __getattr__(name):
    """``softsim.mesh.make_inchworm_mesh`` & co. still resolve, with a ``DeprecationWarning`` (one release)."""
    if name in _MOVED_TO_APP:
        import warnings
        warnings.warn(f"softsim.mesh.{name} moved to softsim.apps.inchworm.{name}; import it from there "
                      "(the old path will be removed in the next release)", DeprecationWarning, stacklevel=2)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            from . import inchworm_body  # the deprecated alias module (core never imports the app itself)
        return getattr(inchworm_body, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
