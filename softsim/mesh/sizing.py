"""Element sizes for tetrahedralisation: a default density from the body's own size, and a check
that a mesh resolves the body's thinnest wall.

The default rule
----------------
When neither ``max_volume`` nor ``target_tets`` is given, the target edge length is

    h = min(t / ELEMENTS_THROUGH_THICKNESS, d / ELEMENTS_ALONG_DIAGONAL)

with ``t`` the thinnest wall of the body (:func:`wall_thickness`) and ``d`` its bounding-box
diagonal, i.e. at least 3 elements through the thinnest wall and 20 along the diagonal. TetGen
gets the volume of a regular tet of edge ``h`` as its maximum tet volume. A body so thin that
this would give more than :data:`DEFAULT_MAX_TETS` tets gets the size of that many instead (and
the coarse-mesh warning).

The wall thickness is found by casting rays from points of the surface (area-weighted sample of
face centroids, fixed seed) into the solid along the inward normal: each ray's first hit is the
local thickness; the :data:`THIN_PERCENTILE` th percentile of these (so that a thin wall making
up a quarter of the surface counts, a sharp edge does not), capped by the smallest extent of the oriented
bounding box, is ``t``. Cavity walls count as walls (rays from a cavity go into the solid too).

The coarse-mesh check
---------------------
A mesh with fewer than :data:`MIN_ELEMENTS_THROUGH_THICKNESS` elements across its thin walls
(:func:`elements_across_thin_walls`: the thin rays' lengths over the local tet edge, measured
where the rays run, so a mesh graded into its thin walls passes) cannot resolve bending or a
pressure gradient through the wall: :func:`coarse_mesh_warning` returns a sentence saying so
(``tetrahedralize`` warns with it).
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
#: Percentile of the (area-weighted) ray-cast thicknesses taken as the thinnest wall: a wall that
#: makes up a quarter of the surface counts, a sharp edge (a wedge's apex) does not.
THIN_PERCENTILE = 25.0
#: The default density never asks for more tets than this (estimated from the volume); a body
#: thinner than that allows gets the coarse-mesh warning and should be given a size explicitly.
DEFAULT_MAX_TETS = 50_000
#: Mean tet volume / TetGen's maximum volume (as in softsim.mesh.tetrahedralize).
_MEAN_TO_MAX_VOLUME = 0.45
#: Rays cast to estimate the wall thickness (each vectorised over all triangles).
N_RAYS = 128
#: Volume of a regular tetrahedron of unit edge, 1 / (6 sqrt 2).
REGULAR_TET_VOLUME = 1.0 / (6.0 * math.sqrt(2.0))


def _first_hit(origin, direction, triangles, eps):
    """Smallest ray parameter t > eps at which ``origin + t * direction`` meets a triangle
    (Möller–Trumbore, inclusive of edges, vectorised over triangles); inf if none."""
    e1, e2 = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    pvec = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    ok = np.abs(det) > 1e-300
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tvec = origin - triangles[:, 0]
    u = np.einsum("ij,ij->i", tvec, pvec) * inv
    qvec = np.cross(tvec, e1)
    v = (qvec @ direction) * inv
    t = np.einsum("ij,ij->i", e2, qvec) * inv
    tol = 1e-9
    hit = ok & (u >= -tol) & (v >= -tol) & (u + v <= 1 + tol) & (t > eps)
    return float(t[hit].min()) if hit.any() else math.inf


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
        Which bound chose ``h``: ``"thickness"`` (``t / 3``), ``"diagonal"`` (``d / 20``) or
        ``"tet cap"`` (the body is too thin for :data:`DEFAULT_MAX_TETS` tets at ``t / 3``).
    """

    edge: float
    max_volume: float
    thickness: float
    diagonal: float
    rule: str

    def describe(self, unit: str = "mm", scale: float = 1.0) -> str:
        """One line for a report; ``scale`` converts the surface unit to ``unit``."""
        chosen = {"thickness": f"thinnest wall {self.thickness * scale:.4g} {unit} / {ELEMENTS_THROUGH_THICKNESS:g}",
                  "diagonal": f"bounding-box diagonal {self.diagonal * scale:.4g} {unit} / {ELEMENTS_ALONG_DIAGONAL:g}",
                  "tet cap": f"the size of {DEFAULT_MAX_TETS:,} tets (thinnest wall {self.thickness * scale:.4g} "
                             f"{unit} would need more)"}[self.rule]
        return (f"default element size {self.edge * scale:.4g} {unit} = {chosen} (the smaller of thinnest "
                f"wall / {ELEMENTS_THROUGH_THICKNESS:g} and diagonal / {ELEMENTS_ALONG_DIAGONAL:g}; "
                f"max tet volume {self.max_volume * scale ** 3:.4g} {unit}^3)")


@dataclass(frozen=True)
class WallRays:
    """Rays cast through the solid from its surface (in the surface's unit).

    Attributes
    ----------
    origins, directions : (k, 3) float arrays
        Start (a face centroid) and unit direction (the inward normal) of each ray that hit.
    lengths : (k,) float array
        Distance to the first surface hit: the local wall thickness.
    thickness : float
        The thinnest wall: :data:`THIN_PERCENTILE` th percentile of ``lengths``, capped by the
        smallest extent of the oriented bounding box.
    """

    origins: np.ndarray
    directions: np.ndarray
    lengths: np.ndarray
    thickness: float


def wall_thickness(surface) -> float:
    """Thinnest wall of a closed surface, in its own unit (see the module notes).

    Parameters
    ----------
    surface : trimesh.Trimesh
        Closed surface oriented out of the solid (as
        :func:`~softsim.mesh.tetrahedralize.check_surface` returns it, or as trimesh's primitives are).
    """
    return wall_rays(surface).thickness


def wall_rays(mesh) -> WallRays:
    """:class:`WallRays` of a closed ``trimesh.Trimesh`` oriented out of the solid."""
    vertices = np.asarray(mesh.vertices, dtype=float)
    triangles = vertices[np.asarray(mesh.faces)]
    normals = np.asarray(mesh.face_normals, dtype=float)
    areas = np.asarray(mesh.area_faces, dtype=float)
    rng = np.random.default_rng(0)
    n = min(N_RAYS, len(triangles))
    sample = rng.choice(len(triangles), size=n, replace=False, p=areas / areas.sum())
    eps = 1e-9 * float(mesh.scale)
    origins, directions = triangles[sample].mean(axis=1), -normals[sample]
    lengths = np.array([_first_hit(o, d, triangles, eps) for o, d in zip(origins, directions)])
    hit = np.isfinite(lengths)
    obb = float(np.min(mesh.bounding_box_oriented.primitive.extents))
    thickness = min(obb, float(np.percentile(lengths[hit], THIN_PERCENTILE))) if hit.any() else obb
    return WallRays(origins[hit], directions[hit], lengths[hit], thickness)


def default_element_size(mesh, *, thickness: float | None = None) -> ElementSize:
    """The default element size of a closed ``trimesh.Trimesh`` oriented out of the solid (the rule
    in the module notes); ``thickness`` skips the wall-thickness estimate when it is known."""
    thickness = wall_thickness(mesh) if thickness is None else float(thickness)
    lo, hi = np.asarray(mesh.bounds, dtype=float)
    diagonal = float(np.linalg.norm(hi - lo))
    by_thickness = thickness / ELEMENTS_THROUGH_THICKNESS
    by_diagonal = diagonal / ELEMENTS_ALONG_DIAGONAL
    edge, rule = (by_thickness, "thickness") if by_thickness <= by_diagonal else (by_diagonal, "diagonal")
    volume = abs(float(mesh.volume)) if mesh.is_watertight else float(mesh.convex_hull.volume)
    capped = volume / (_MEAN_TO_MAX_VOLUME * DEFAULT_MAX_TETS)
    if regular_tet_volume(edge) < capped:
        edge, rule = regular_tet_edge(capped), "tet cap"
    return ElementSize(edge, regular_tet_volume(edge), thickness, diagonal, rule)


def elements_across_thin_walls(nodes, tets, rays: WallRays) -> float:
    """Elements across the body's thin walls: for each ray no longer than 1.5 times the thinnest
    wall, its length over the mean edge of the tets nearest (by centroid) to 5 points along it;
    the median over those rays (the mean tet size instead if no ray hit). All in one unit."""
    from scipy.spatial import cKDTree

    nodes, tets = np.asarray(nodes, dtype=float), np.asarray(tets)[:, :4]
    corners = nodes[tets]
    pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    edge = np.mean([np.linalg.norm(corners[:, a] - corners[:, b], axis=1) for a, b in pairs], axis=0)
    thin = rays.lengths <= 1.5 * rays.thickness
    if not thin.any():
        volume = float(np.abs(np.einsum("ij,ij->i", corners[:, 1] - corners[:, 0], np.cross(
            corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 0]))).sum() / 6.0)
        return rays.thickness / regular_tet_edge(volume / len(tets))
    fractions = np.linspace(0.1, 0.9, 5)
    points = (rays.origins[thin, None, :] + fractions[None, :, None] * rays.lengths[thin, None, None]
              * rays.directions[thin, None, :])
    _, nearest = cKDTree(corners.mean(axis=1)).query(points.reshape(-1, 3))
    local = edge[nearest].reshape(points.shape[:2]).mean(axis=1)
    return float(np.median(rays.lengths[thin] / local))


def coarse_mesh_warning(nodes, tets, rays: WallRays, unit: str = "") -> str | None:
    """A sentence saying that a mesh is too coarse for its thin walls
    (:func:`elements_across_thin_walls` below :data:`MIN_ELEMENTS_THROUGH_THICKNESS`), or ``None``."""
    across = elements_across_thin_walls(nodes, tets, rays)
    if across >= MIN_ELEMENTS_THROUGH_THICKNESS:
        return None
    suffix = f" {unit}" if unit else ""
    return (f"mesh is too coarse to be trusted: {len(tets)} tets give about {across:.2g} elements through the "
            f"thinnest wall ({rays.thickness:.4g}{suffix}); results of such a mesh are far from converged. Ask "
            f"for at least {MIN_ELEMENTS_THROUGH_THICKNESS:g} (better {ELEMENTS_THROUGH_THICKNESS:g}; leave "
            f"max_volume/target_tets out for the default density)")
