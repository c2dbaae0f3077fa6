"""Closed triangle surface → tetrahedral `TetMesh`, through TetGen.

The surface is checked first (non-empty, finite, watertight, consistently wound; TetGen itself
reports self-intersections), then meshed with a maximum tet volume (or a target tet count, reached
by rescaling the maximum volume) and quality bounds (radius-edge ratio, minimum dihedral angle).
If TetGen fails with the requested quality it is retried once with relaxed quality before a
:class:`~softsim.errors.MeshError` is raised.
"""
from __future__ import annotations

import contextlib
import math
import os
import sys
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

from ..errors import MeshError
from ..units import length_scale
from .tetmesh import TetMesh, signed_volumes

#: Quality used by default: TetGen's ``-q1.5/10`` (radius-edge <= 1.5, dihedral >= 10 deg).
DEFAULT_RADIUS_EDGE = 1.5
DEFAULT_MIN_DIHEDRAL_DEG = 10.0
#: Quality of the single relaxed retry.
RELAXED_RADIUS_EDGE = 2.5
RELAXED_MIN_DIHEDRAL_DEG = 0.0
#: Tet count reached by ``target_tets`` within this relative tolerance (or after a few tries).
TARGET_TOLERANCE = 0.15
_TARGET_ITERATIONS = 4
#: Mean tet volume / maximum tet volume that TetGen typically produces (first guess only).
_MEAN_TO_MAX_VOLUME = 0.45
#: TetGen optimisation: level 9, all operations (flips, smoothing, insertion), target max
#: dihedral 165 deg. Cuts the worst slivers of the inchworm body from ~1.6 deg to ~4 deg.
_OPTIMISE = "O9/7o/165"
#: Files TetGen writes into the working directory when it finds self-intersections.
_TETGEN_DEBUG_FILES = ("_skipped.face", "_skipped.node")
ENGINES = ("tetgen", "tetwild")
_TETWILD_HINT = " (or pass engine='tetwild' to mesh a dirty surface, if pytetwild is installed)"


@dataclass(frozen=True)
class TetSettings:
    """Tetrahedralisation controls (lengths in the surface's own unit).

    Parameters
    ----------
    max_volume : float, optional
        Largest tet volume, in (surface unit)³. Mutually exclusive with ``target_tets``.
    target_tets : int, optional
        Approximate number of tets wanted (within :data:`TARGET_TOLERANCE` when reachable).
    min_dihedral_deg : float
        Lower bound on dihedral angles TetGen tries to enforce, degrees (0 – 25).
    radius_edge : float
        Upper bound on the circumradius / shortest-edge ratio (>= 1.0; 1.5 – 2 are robust).
    engine : {"tetgen", "tetwild"}
        ``"tetgen"`` (default): exact, fast, needs a clean surface. ``"tetwild"``: the optional
        ``pytetwild`` package (needs ``pyvista``), which meshes dirty surfaces (open,
        self-intersecting) approximately (within ~0.1 % of the bounding-box diagonal), tens of
        times slower; it ignores the quality bounds (it optimises its own energy).
    """

    max_volume: float | None = None
    target_tets: int | None = None
    min_dihedral_deg: float = DEFAULT_MIN_DIHEDRAL_DEG
    radius_edge: float = DEFAULT_RADIUS_EDGE
    engine: str = "tetgen"

    def __post_init__(self):
        if self.engine not in ENGINES:
            raise MeshError(f"unknown tetrahedralisation engine {self.engine!r}; expected one of {ENGINES}")
        if self.max_volume is not None and self.target_tets is not None:
            raise MeshError("give either max_volume or target_tets, not both")
        if self.max_volume is not None and not (math.isfinite(self.max_volume) and self.max_volume > 0):
            raise MeshError(f"max_volume must be a positive finite volume, got {self.max_volume}")
        if self.target_tets is not None and int(self.target_tets) < 1:
            raise MeshError(f"target_tets must be >= 1, got {self.target_tets}")
        if not 0.0 <= self.min_dihedral_deg <= 25.0:
            raise MeshError(f"min_dihedral must be in [0, 25] degrees (TetGen may not terminate above), "
                            f"got {self.min_dihedral_deg}")
        if not self.radius_edge >= 1.0:
            raise MeshError(f"radius_edge must be >= 1.0, got {self.radius_edge}")

    def as_dict(self) -> dict:
        return asdict(self)


def as_trimesh(surface) -> trimesh.Trimesh:
    """Accept a ``trimesh.Trimesh`` or a ``(vertices, faces)`` pair; return a Trimesh (no processing
    that could hide defects: duplicate vertices are merged, nothing else is repaired)."""
    if isinstance(surface, trimesh.Trimesh):
        return surface
    if isinstance(surface, trimesh.Scene):
        geoms = [g for g in surface.geometry.values() if isinstance(g, trimesh.Trimesh)]
        if not geoms:
            raise MeshError("the file contains no triangle surface")
        return trimesh.util.concatenate(geoms)
    try:
        vertices, faces = surface
    except (TypeError, ValueError):
        raise MeshError(f"expected a trimesh.Trimesh or (vertices, faces), got {type(surface).__name__}") from None
    vertices, faces = np.asarray(vertices, dtype=float), np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError(f"surface needs (n, 3) vertices and (f, 3) faces, got {vertices.shape} and {faces.shape}")
    return trimesh.Trimesh(vertices, faces, process=False)


def check_surface(surface) -> trimesh.Trimesh:
    """Check that a surface encloses a volume; return it outward-oriented.

    Raises
    ------
    MeshError
        Empty surface, NaN/inf coordinates, open boundary (not watertight), inconsistent winding,
        or zero enclosed volume. Self-intersections are detected by TetGen in :func:`tetrahedralize`.
    """
    mesh = as_trimesh(surface)
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise MeshError("surface is empty (no triangles)")
    if not np.all(np.isfinite(mesh.vertices)):
        n_bad = int((~np.all(np.isfinite(mesh.vertices), axis=1)).sum())
        raise MeshError(f"surface has {n_bad} vertices with NaN/inf coordinates")
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True, validate=False)  # merge duplicates
    mesh.remove_unreferenced_vertices()
    areas = mesh.area_faces
    if (areas <= 1e-12 * max(mesh.scale, 1e-300) ** 2).any():
        mesh.update_faces(areas > 1e-12 * mesh.scale ** 2)  # drop zero-area (degenerate) triangles
    if not mesh.is_watertight:
        edges = mesh.edges_sorted
        _, counts = np.unique(edges, axis=0, return_counts=True)
        n_open, n_nonmanifold = int((counts == 1).sum()), int((counts > 2).sum())
        raise MeshError(f"surface is not watertight: {n_open} open boundary edges, "
                        f"{n_nonmanifold} non-manifold edges (close the holes before meshing)")
    if not mesh.is_winding_consistent:
        raise MeshError("surface has inconsistent winding (some triangles face inward, others outward)")
    volume = float(mesh.volume)
    if abs(volume) <= 1e-12 * mesh.scale ** 3:
        raise MeshError("surface encloses zero volume")
    if volume < 0:  # consistently wound but inside-out: flip
        mesh.invert()
    return mesh


def tetrahedralize(surface, *, max_volume=None, target_tets=None,
                   min_dihedral=DEFAULT_MIN_DIHEDRAL_DEG, radius_edge=DEFAULT_RADIUS_EDGE,
                   units: str = "m", check: bool = True, engine: str = "tetgen") -> TetMesh:
    """Tetrahedralise a closed triangle surface.

    Parameters
    ----------
    surface : trimesh.Trimesh or (vertices, faces)
        Closed, consistently wound surface, coordinates in ``units``.
    max_volume : float, optional
        Largest tet volume in ``units``³.
    target_tets : int, optional
        Approximate tet count wanted; the maximum volume is adjusted over a few TetGen runs.
    min_dihedral : float
        Minimum dihedral angle bound, degrees.
    radius_edge : float
        Radius-edge ratio bound (TetGen ``-q``).
    units : {"m", "mm", "cm"}
        Length unit of the surface coordinates; the result is in metres.
    check : bool
        Run :func:`check_surface` first (default). Disable only for trusted input.
    engine : {"tetgen", "tetwild"}
        Mesher (see :class:`TetSettings`); with ``"tetwild"`` only emptiness and NaN/inf are
        checked, since open or self-intersecting surfaces are what it is for.

    Returns
    -------
    TetMesh
        Positively oriented tets, vertices in metres, all in region 0.

    Raises
    ------
    MeshError
        Bad surface (see :func:`check_surface`), self-intersection, or TetGen failure even with
        relaxed quality.
    """
    settings = TetSettings(max_volume, target_tets, float(min_dihedral), float(radius_edge), engine)
    if settings.engine == "tetwild":
        return _tetrahedralize_tetwild(as_trimesh(surface), settings, units)
    try:
        mesh = check_surface(surface) if check else as_trimesh(surface)
    except MeshError as exc:
        if "watertight" in str(exc) or "winding" in str(exc):
            raise MeshError(f"{exc}{_TETWILD_HINT}") from None
        raise
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int32)
    if settings.target_tets is not None:
        nodes, tets = _mesh_to_target(vertices, faces, abs(float(mesh.volume)), settings)
    else:
        nodes, tets = _run_with_retry(vertices, faces, settings.max_volume, settings)
    return TetMesh.from_arrays(nodes * length_scale(units), tets, fix_orientation=True, drop_unused=True)


def _mesh_to_target(vertices, faces, volume, settings: TetSettings):
    """Rescale the maximum volume until the tet count is within TARGET_TOLERANCE of the target."""
    target = int(settings.target_tets)
    max_volume = volume / (target * _MEAN_TO_MAX_VOLUME)
    best = None
    for _ in range(_TARGET_ITERATIONS):
        nodes, tets = _run_with_retry(vertices, faces, max_volume, settings)
        error = len(tets) / target - 1.0
        if best is None or abs(error) < abs(best[0]):
            best = (error, nodes, tets)
        if abs(error) <= TARGET_TOLERANCE:
            break
        max_volume *= (len(tets) / target) ** 1.1  # count ~ 1 / max_volume
    if abs(best[0]) > TARGET_TOLERANCE:
        warnings.warn(f"target_tets={target} not reached: got {len(best[2])} tets (a surface of "
                      f"{len(faces)} triangles bounds the coarsest mesh; remesh the surface to go lower)",
                      UserWarning, stacklevel=3)
    return best[1], best[2]


def _run_with_retry(vertices, faces, max_volume, settings: TetSettings):
    try:
        return _run_tetgen(vertices, faces, max_volume, settings.radius_edge, settings.min_dihedral_deg)
    except MeshError:
        raise
    except RuntimeError as first:
        try:
            return _run_tetgen(vertices, faces, max_volume, max(settings.radius_edge, RELAXED_RADIUS_EDGE),
                               RELAXED_MIN_DIHEDRAL_DEG)
        except MeshError:
            raise
        except RuntimeError as second:
            raise MeshError(f"tetrahedraliser (TetGen) failed: {first}; retry with relaxed quality "
                            f"(radius-edge {RELAXED_RADIUS_EDGE}, no dihedral bound) failed too: {second}") from second


@contextlib.contextmanager
def _silenced_stdout():
    """Silence C-level stdout (the TetGen wrapper prints progress lines with printf)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):  # no real fd 1 (e.g. some embedded interpreters)
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _run_tetgen(vertices, faces, max_volume, radius_edge, min_dihedral):
    import tetgen

    switches = f"pq{radius_edge:g}/{min_dihedral:g}"
    if max_volume is not None:
        switches += f"a{max_volume:.9g}"
    switches += _OPTIMISE + "zQ"  # mesh optimisation, zero-based indices, quiet
    leftovers = [Path(name) for name in _TETGEN_DEBUG_FILES if not Path(name).exists()]
    try:
        with _silenced_stdout():
            nodes, tets, *_ = tetgen.TetGen(vertices, faces).tetrahedralize(switches=switches)
    except RuntimeError as exc:
        if "self-intersect" in str(exc).lower():
            raise MeshError(f"surface self-intersects ({exc}); repair it (e.g. boolean union) before "
                            f"meshing{_TETWILD_HINT}") from exc
        raise
    finally:  # TetGen drops the offending faces into the working directory; don't litter it
        for leftover in leftovers:
            leftover.unlink(missing_ok=True)
    tets = np.asarray(tets, dtype=np.int64)[:, :4]
    if len(tets) == 0:
        raise RuntimeError("TetGen produced no tetrahedra")
    nodes = np.asarray(nodes, dtype=np.float64)
    if (np.abs(signed_volumes(nodes, tets)) == 0).any():
        raise RuntimeError("TetGen produced zero-volume tetrahedra")
    return nodes, tets


def _tetrahedralize_tetwild(surface: trimesh.Trimesh, settings: TetSettings, units: str) -> TetMesh:
    """Mesh a (possibly dirty) surface with fTetWild through the optional ``pytetwild`` package."""
    try:
        import pytetwild
    except ImportError as exc:
        raise MeshError(f"engine='tetwild' needs the optional packages pytetwild and pyvista "
                        f"(pip install pytetwild pyvista): {exc}") from None
    if len(surface.faces) == 0:
        raise MeshError("surface is empty (no triangles)")
    if not np.all(np.isfinite(surface.vertices)):
        raise MeshError("surface has vertices with NaN/inf coordinates")
    vertices = np.asarray(surface.vertices, dtype=np.float64)
    faces = np.asarray(surface.faces, dtype=np.int32)
    # Volume estimate for sizing: the convex hull bounds it; closed surfaces give it exactly.
    volume = abs(float(surface.volume)) if surface.is_watertight else float(surface.convex_hull.volume)
    if settings.max_volume is not None:
        mean_volume = _MEAN_TO_MAX_VOLUME * settings.max_volume
    elif settings.target_tets is not None:
        mean_volume = volume / int(settings.target_tets)
    else:
        mean_volume = None

    def run(mean_tet_volume):
        kwargs = {} if mean_tet_volume is None else {"edge_length_abs": (6 * np.sqrt(2) * mean_tet_volume) ** (1 / 3)}
        try:
            with _silenced_stdout():
                nodes, tets = pytetwild.tetrahedralize(vertices, faces, quiet=True, **kwargs)
        except Exception as exc:  # pragma: no cover - depends on the external mesher
            raise MeshError(f"tetrahedraliser (fTetWild) failed: {exc}") from exc
        if len(tets) == 0:
            raise MeshError("tetrahedraliser (fTetWild) produced no tetrahedra (is the surface closed at all?)")
        return np.asarray(nodes, dtype=np.float64), np.asarray(tets, dtype=np.int64)

    nodes, tets = run(mean_volume)
    if settings.target_tets is not None and abs(len(tets) / settings.target_tets - 1) > TARGET_TOLERANCE:
        nodes, tets = run(mean_volume * len(tets) / settings.target_tets)  # one correction
    return TetMesh.from_arrays(nodes * length_scale(units), tets, fix_orientation=True, drop_unused=True)
