"""Quadratic (10-node) tetrahedral meshes from linear ones.

:func:`to_quadratic` inserts one node per unique edge of a linear :class:`TetMesh` (shared by all
the tets around the edge), at the edge's midpoint; when the surface the mesh was made from is
known (a ``trimesh.Trimesh`` or the STL/OBJ/PLY/OFF file), the mid-edge nodes of the boundary
edges move to their closest point on it, so that curved boundaries are represented to second
order instead of by flat facets. A snap is refused when it is far for the edge (a boundary edge
that cuts across a concave part of the surface) and undone when it would invert or nearly invert
an element: ``det J`` of every curved tet is checked at
:data:`~softsim.mesh.shape_functions.JACOBIAN_CHECK_POINTS` (the 10 nodes, the centroid, the face
centroids, the points of the 4-point quadratic and 5-point cubic rules) and must stay above
``min_jacobian_ratio`` times the straight tet's (``6 V``). :func:`to_linear` goes back.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshError
from ..units import length_scale
from .shape_functions import TET10_EDGES, jacobian_determinants
from .tetmesh import TetMesh, signed_volumes

#: A snap farther than this fraction of its edge's length is refused.
DEFAULT_MAX_SNAP_RATIO = 0.25
#: A snapped tet's smallest ``det J`` must stay above this fraction of its straight ``det J`` (6 V).
DEFAULT_MIN_JACOBIAN_RATIO = 0.2
#: The input surface must pass within this fraction of the bounding-box diagonal of every boundary corner.
SURFACE_MATCH_TOLERANCE = 0.1


@dataclass(frozen=True)
class SnapReport:
    """What :func:`to_quadratic` did with the boundary mid-edge nodes.

    Attributes
    ----------
    n_boundary_nodes : int
        Mid-edge nodes on boundary edges.
    n_snapped : int
        Those moved onto the surface (and kept).
    n_too_far : int
        Snaps refused because the closest point was farther than ``max_snap_ratio`` × edge length.
    n_undone : int
        Snaps undone because they inverted or nearly inverted a tet.
    max_distance : float
        Largest distance a kept snap moved a node, m.
    min_jacobian_ratio : float
        Smallest ``det J / (6 V)`` over the check points of the curved tets (1 if none).
    """

    n_boundary_nodes: int
    n_snapped: int
    n_too_far: int
    n_undone: int
    max_distance: float
    min_jacobian_ratio: float


def to_quadratic(mesh: TetMesh, surface=None, *, surface_units: str = "mm",
                 max_snap_ratio: float = DEFAULT_MAX_SNAP_RATIO,
                 min_jacobian_ratio: float = DEFAULT_MIN_JACOBIAN_RATIO, return_report: bool = False):
    """The quadratic (10-node) version of a linear tet mesh.

    Parameters
    ----------
    mesh : TetMesh
        Linear mesh (``order == 1``), in metres.
    surface : trimesh.Trimesh, str or Path, optional
        The surface the mesh was made from: a ``Trimesh`` in metres, or a surface file (read in
        ``surface_units``). When given, boundary mid-edge nodes snap to their closest point on it.
    surface_units : {"mm", "cm", "m"}
        Length unit of a surface *file* (default millimetres, as CAD files and :func:`load_mesh`).
    max_snap_ratio : float
        A snap farther than this fraction of the edge's length is refused.
    min_jacobian_ratio : float
        In (0, 1): a snap is undone when a tet's smallest ``det J`` falls below this fraction of
        its straight ``det J`` (6 × corner volume).
    return_report : bool
        Also return a :class:`SnapReport`.

    Returns
    -------
    TetMesh or (TetMesh, SnapReport)
        ``order == 2``: the same corner vertices first (same indices), then one node per unique
        corner edge, numbered in the lexicographic order of the edge's sorted corner indices (as
        :meth:`TetMesh.edges`); ``tets`` (m, 10) in VTK_QUADRATIC_TETRA order; the regions, region
        names and named surfaces (corner triangles) carried over.

    Raises
    ------
    MeshError
        If the mesh is already quadratic, the surface is unreadable or does not match the mesh
        (a boundary corner farther than 10 % of the body's size from it: wrong units?), or a
        parameter is out of range.

    Examples
    --------
    >>> from softsim.mesh import box_mesh, to_quadratic
    >>> linear = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    >>> quadratic = to_quadratic(linear)
    >>> quadratic.order, quadratic.tets.shape, quadratic.n_vertices - linear.n_vertices == len(linear.edges())
    (2, (12, 10), True)
    """
    if mesh.order != 1:
        raise MeshError("to_quadratic needs a linear mesh (order 1); this one is already quadratic")
    if not 0.0 < float(min_jacobian_ratio) < 1.0:
        raise MeshError(f"min_jacobian_ratio must be in (0, 1), got {min_jacobian_ratio}")
    if not float(max_snap_ratio) >= 0.0:
        raise MeshError(f"max_snap_ratio must be >= 0, got {max_snap_ratio}")
    n, m = mesh.n_vertices, mesh.n_tets
    ends = np.sort(mesh.tets[:, TET10_EDGES].reshape(-1, 2), axis=1)
    key = ends[:, 0] * np.int64(n) + ends[:, 1]
    unique_keys, inverse = np.unique(key, return_inverse=True)
    edges = np.stack([unique_keys // n, unique_keys % n], axis=1)
    vertices = np.vstack([mesh.vertices, 0.5 * (mesh.vertices[edges[:, 0]] + mesh.vertices[edges[:, 1]])])
    tets = np.hstack([mesh.tets, n + inverse.reshape(m, 6)])
    out = TetMesh(vertices, tets, mesh.regions.copy(), dict(mesh.region_names),
                  {k: v.copy() for k, v in mesh.surfaces.items()})
    report = SnapReport(0, 0, 0, 0, 0.0, 1.0)
    if surface is not None:
        snapped, report = _snap_boundary(out, edges, _as_trimesh(surface, surface_units),
                                         float(max_snap_ratio), float(min_jacobian_ratio))
        out = TetMesh(snapped, out.tets, out.regions, out.region_names, out.surfaces)
    return (out, report) if return_report else out


def to_linear(mesh: TetMesh) -> TetMesh:
    """The linear mesh of a quadratic one's corners (mid-edge nodes dropped, corners renumbered
    in their order); a linear mesh is returned as a copy."""
    if mesh.order == 1:
        return mesh.copy()
    return TetMesh.from_arrays(mesh.vertices, mesh.corner_tets, mesh.regions.copy(), dict(mesh.region_names),
                               drop_unused=True, surfaces={k: v.copy() for k, v in mesh.surfaces.items()})


def _as_trimesh(surface, units):
    import trimesh

    if isinstance(surface, trimesh.Trimesh):
        return surface
    if isinstance(surface, (str, Path)):
        from .io import load_surface

        loaded = load_surface(surface)
        return trimesh.Trimesh(np.asarray(loaded.vertices) * length_scale(units), loaded.faces, process=False)
    raise MeshError(f"surface must be a trimesh.Trimesh (in metres) or a surface file, got {type(surface).__name__}")


def _closest(surface, points):
    import trimesh

    closest, distance, _ = trimesh.proximity.closest_point(surface, points)
    return np.asarray(closest, dtype=float), np.asarray(distance, dtype=float)


def _snap_boundary(straight, edges, surface, max_snap_ratio, min_jacobian_ratio):
    """Positions of ``straight``'s nodes with its boundary mid-edge nodes snapped, and the report."""
    vertices, tets = straight.vertices, straight.tets
    n = len(vertices) - len(edges)
    faces = straight.boundary_faces_quadratic()
    corners = np.unique(faces[:, :3])
    size = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    _, corner_distance = _closest(surface, vertices[corners])
    if corner_distance.max() > SURFACE_MATCH_TOLERANCE * size:
        worst = int(np.argmax(corner_distance))
        raise MeshError(f"the surface does not match the mesh: boundary vertex {int(corners[worst])} is "
                        f"{corner_distance[worst]:.3g} m from it ({corner_distance[worst] / size:.1%} of the body's size; "
                        "is the surface in metres, or surface_units right?)")
    nodes = np.unique(faces[:, 3:])
    target, distance = _closest(surface, vertices[nodes])
    ends = edges[nodes - n]
    length = np.linalg.norm(vertices[ends[:, 1]] - vertices[ends[:, 0]], axis=1)
    near = distance <= max_snap_ratio * length
    moved = nodes[near]
    snapped = vertices.copy()
    snapped[moved] = target[near]
    straight_det = 6.0 * signed_volumes(vertices, tets)
    is_moved = np.zeros(len(vertices), dtype=bool)
    is_moved[moved] = True
    undone = 0
    min_ratio = 1.0
    while True:
        touched = np.flatnonzero(is_moved[tets[:, 4:]].any(axis=1))
        if not len(touched):
            break
        ratio = jacobian_determinants(snapped[tets[touched]]).min(axis=1) / straight_det[touched]
        bad = touched[ratio < min_jacobian_ratio]
        if not len(bad):
            min_ratio = float(ratio.min())
            break
        revert = np.unique(tets[bad, 4:])
        revert = revert[is_moved[revert]]
        snapped[revert] = vertices[revert]
        is_moved[revert] = False
        undone += len(revert)
    kept = is_moved[nodes]
    report = SnapReport(n_boundary_nodes=len(nodes), n_snapped=int(kept.sum()), n_too_far=int((~near).sum()),
                        n_undone=undone, max_distance=float(distance[kept].max()) if kept.any() else 0.0,
                        min_jacobian_ratio=min_ratio)
    return snapped, report
