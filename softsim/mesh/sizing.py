"""Element sizes for tetrahedralisation: a default density from the body's own size, and a check
that a mesh resolves the body's thinnest wall.

The default rule
----------------
When neither ``max_volume`` nor ``target_tets`` is given, the target edge length is

    h = min(t / ELEMENTS_THROUGH_THICKNESS, d / ELEMENTS_ALONG_DIAGONAL)

with ``t`` the thinnest wall of the body (:func:`wall_thickness`) and ``d`` its bounding-box
diagonal, i.e. at least 3 elements through the thinnest wall and 20 along the diagonal. TetGen
gets the volume of a regular tet of edge ``h`` as its maximum tet volume.

The wall thickness is found by casting rays from points of the surface (area-weighted sample of
face centroids, fixed seed) into the solid along the inward normal: each ray's first hit is the
local thickness; the :data:`THIN_PERCENTILE` th percentile of these (so that a thin flange
counts, but a single grazing ray does not), capped by the smallest extent of the oriented
bounding box, is ``t``. Cavity walls count as walls (rays from a cavity go into the solid too).

The coarse-mesh check
---------------------
A mesh whose mean edge (that of a regular tet of its mean volume) is longer than ``t /``
:data:`MIN_ELEMENTS_THROUGH_THICKNESS` cannot resolve bending or a pressure gradient through the
wall: :func:`coarse_mesh_warning` returns a sentence saying so (``tetrahedralize`` warns with it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Default rule: elements through the thinnest wall, and along the bounding-box diagonal.
ELEMENTS_THROUGH_THICKNESS = 3.0
ELEMENTS_ALONG_DIAGONAL = 20.0
#: Fewer (mean) elements than this through the thinnest wall: the mesh is called too coarse.
MIN_ELEMENTS_THROUGH_THICKNESS = 2.0
#: Percentile of the ray-cast thicknesses taken as the thinnest wall.
THIN_PERCENTILE = 5.0
#: Rays cast to estimate the wall thickness (each vectorised over all triangles).
N_RAYS = 128
#: Volume of a regular tetrahedron of unit edge, 1 / (6 sqrt 2).
REGULAR_TET_VOLUME = 1.0 / (6.0 * math.sqrt(2.0))


def regular_tet_volume(edge: float) -> float:
    """Volume of a regular tetrahedron of edge ``edge`` (any unit; the result in its cube)."""
    return REGULAR_TET_VOLUME * float(edge) ** 3


def regular_tet_edge(volume: float) -> float:
    """Edge of the regular tetrahedron of volume ``volume``."""
    return (float(volume) / REGULAR_TET_VOLUME) ** (1.0 / 3.0)


@dataclass(frozen=True)
class ElementSize:
    """An element size chosen for a surface (lengths in the surface's unit).

    Attributes
    ----------
    edge : float
        Target edge length ``h``.
    max_volume : float
        Maximum tet volume handed to TetGen: the regular tet of edge ``h``.
    thickness : float
        Thinnest wall of the body (:func:`wall_thickness`).
    diagonal : float
        Bounding-box diagonal.
    rule : str
        Which bound chose ``h``: ``"thickness"`` (``t / 3``) or ``"diagonal"`` (``d / 20``).
    """

    edge: float
    max_volume: float
    thickness: float
    diagonal: float
    rule: str

    def describe(self, unit: str = "mm", scale: float = 1.0) -> str:
        """One line for a report; ``scale`` converts the surface unit to ``unit``."""
        chosen = (f"thinnest wall {self.thickness * scale:.4g} {unit} / {ELEMENTS_THROUGH_THICKNESS:g}"
                  if self.rule == "thickness" else
                  f"bounding-box diagonal {self.diagonal * scale:.4g} {unit} / {ELEMENTS_ALONG_DIAGONAL:g}")
        return (f"default element size {self.edge * scale:.4g} {unit} = {chosen} (the smaller of thinnest "
                f"wall / {ELEMENTS_THROUGH_THICKNESS:g} and diagonal / {ELEMENTS_ALONG_DIAGONAL:g}; "
                f"max tet volume {self.max_volume * scale ** 3:.4g} {unit}^3)")


def wall_thickness(surface) -> float:
    """Thinnest wall of a closed surface, in its own unit (see the module notes).

    Parameters
    ----------
    surface : trimesh.Trimesh or (vertices, faces)
        Closed surface (it is checked and oriented out of the solid first).
    """
    from .tetrahedralize import _check_and_split

    return oriented_wall_thickness(_check_and_split(surface)[0])


def oriented_wall_thickness(mesh) -> float:
    """:func:`wall_thickness` of a ``trimesh.Trimesh`` already checked and oriented out of the solid."""
    from .tetrahedralize import _first_hit

    vertices = np.asarray(mesh.vertices, dtype=float)
    triangles = vertices[np.asarray(mesh.faces)]
    normals = np.asarray(mesh.face_normals, dtype=float)
    areas = np.asarray(mesh.area_faces, dtype=float)
    rng = np.random.default_rng(0)
    n = min(N_RAYS, len(triangles))
    sample = rng.choice(len(triangles), size=n, replace=False, p=areas / areas.sum())
    eps = 1e-9 * float(mesh.scale)
    hits = np.array([_first_hit(triangles[f].mean(axis=0), -normals[f], triangles, eps) for f in sample])
    hits = hits[np.isfinite(hits)]
    obb = float(np.min(mesh.bounding_box_oriented.primitive.extents))
    if len(hits) == 0:
        return obb
    return min(obb, float(np.percentile(hits, THIN_PERCENTILE)))


def default_element_size(surface, *, thickness: float | None = None) -> ElementSize:
    """The default element size of a closed surface (the rule in the module notes); ``thickness``
    skips the wall-thickness estimate when it is known."""
    from .tetrahedralize import as_trimesh

    mesh = as_trimesh(surface)
    thickness = wall_thickness(mesh) if thickness is None else float(thickness)
    lo, hi = np.asarray(mesh.bounds, dtype=float)
    diagonal = float(np.linalg.norm(hi - lo))
    by_thickness = thickness / ELEMENTS_THROUGH_THICKNESS
    by_diagonal = diagonal / ELEMENTS_ALONG_DIAGONAL
    edge, rule = (by_thickness, "thickness") if by_thickness <= by_diagonal else (by_diagonal, "diagonal")
    return ElementSize(edge, regular_tet_volume(edge), thickness, diagonal, rule)


def elements_through_thickness(n_tets: int, volume: float, thickness: float) -> float:
    """Mean number of elements across a wall of ``thickness``: ``thickness`` over the edge of the
    regular tet of the mesh's mean tet volume (``volume / n_tets``), all in one unit."""
    return float(thickness) / regular_tet_edge(float(volume) / max(int(n_tets), 1))


def coarse_mesh_warning(n_tets: int, volume: float, thickness: float, unit: str = "") -> str | None:
    """A sentence saying that a mesh is too coarse for its thinnest wall, or ``None`` if it has at
    least :data:`MIN_ELEMENTS_THROUGH_THICKNESS` (mean) elements through it."""
    across = elements_through_thickness(n_tets, volume, thickness)
    if across >= MIN_ELEMENTS_THROUGH_THICKNESS:
        return None
    suffix = f" {unit}" if unit else ""
    return (f"mesh is too coarse to be trusted: {n_tets} tets give about {across:.2g} elements through the "
            f"thinnest wall ({thickness:.4g}{suffix}); results of such a mesh are far from converged. Ask "
            f"for at least {MIN_ELEMENTS_THROUGH_THICKNESS:g} (better {ELEMENTS_THROUGH_THICKNESS:g}; leave "
            f"max_volume/target_tets out for the default density)")
