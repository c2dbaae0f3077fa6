"""Closed triangle surface → tetrahedral `TetMesh`, through TetGen.

The surface is checked first (non-empty, finite, watertight, consistently wound; TetGen itself
reports self-intersections), then meshed with a maximum tet volume (or a target tet count, reached
by rescaling the maximum volume) and quality bounds (radius-edge ratio, minimum dihedral angle).
If TetGen fails with the requested quality it is retried once with relaxed quality before a
:class:`~softsim.errors.MeshError` is raised.

Several shells
--------------
A surface may consist of several closed shells (connected face sets). Their nesting is found
from winding numbers: a shell inside an odd number of others bounds a **cavity** (a sealed void,
e.g. a pneumatic chamber), any other shell bounds a **body** (a top-level body, or a body lying
in another body's cavity). Each shell is oriented out of the solid (inner shells that point into
the solid are flipped), TetGen gets a hole point inside every cavity and a region point inside
every body, so cavities stay empty and each body gets its own ``region`` label (``body_0``,
``body_1``, ... by decreasing volume). The resulting :class:`TetMesh` carries every shell as a
named boundary face set in ``surfaces`` (``outer_<k>`` for body ``k``'s outer shell,
``cavity_<j>`` for cavity ``j``), oriented out of the solid, i.e. *into* a cavity, ready for a
pressure load. A single-shell surface is meshed exactly as before (no seeds, no ``surfaces``).

The tet volume is always checked against the signed volume of the surface (outer shells minus
cavities); a mismatch above :data:`VOLUME_TOLERANCE` raises :class:`~softsim.errors.MeshError`.

Quality
-------
TetGen enforces the radius-edge bound; the minimum dihedral angle is a *target* of its
optimisation, not a guarantee (slivers whose four corners lie on the boundary, and the
surface's own sharp edges, can stay below it). :func:`dihedral_shortfall` says by how much
a mesh misses the requested bound; ``softsim mesh`` warns about it.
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

from ..errors import MeshError


class _ImportedOnUse:
    """``trimesh``, imported at its first use: importing it (and the parts of SciPy it loads)
    takes ~1 s, which every ``import softsim`` paid, also the processes that never mesh
    (issue 30, the first minute)."""

    def __getattr__(self, name):
        import trimesh as module

        return getattr(module, name)


trimesh = _ImportedOnUse()
from ..units import length_scale
from .sizing import _first_hit, coarse_mesh_warning, default_element_size, wall_rays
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
#: Largest relative difference allowed between the tet volume and the surface's signed volume.
VOLUME_TOLERANCE = 1e-6
#: Dihedral angles this far (degrees) below the requested bound are not reported as a shortfall.
DIHEDRAL_SLACK_DEG = 0.5
#: Measured cost of TetGen with this module's switches, one core of a shared 2-core machine: a
#: sphere to 172k tets took 13.8 s (80 us/tet) and ~330 B/tet of extra resident memory.
SECONDS_PER_TET = 8.0e-5
BYTES_PER_TET = 500.0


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
        Minimum dihedral angle TetGen aims at, degrees (0 – 25); a target of its optimisation,
        not a guarantee (see :func:`dihedral_shortfall`).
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


@dataclass(frozen=True)
class Shell:
    """One closed shell (connected face set) of a surface, after orientation.

    Attributes
    ----------
    faces : (k,) int array
        Indices of the shell's triangles in the checked surface.
    depth : int
        Number of other shells that enclose it: even for a body's outer shell, odd for a cavity.
    parent : int
        Index (in the shell list) of the innermost shell enclosing it, -1 for a top-level shell.
    volume : float
        Signed volume enclosed, in (surface unit)³: positive for a body, negative for a cavity.
    area : float
        Surface area in (surface unit)².
    name : str
        ``outer_<k>`` (outer shell of body ``k``) or ``cavity_<j>``.
    reoriented : bool
        Its triangles were flipped to point out of the solid.
    bounds : (2, 3) float array
        Axis-aligned bounding box in the surface unit.
    """

    faces: np.ndarray
    depth: int
    parent: int
    volume: float
    area: float
    name: str
    reoriented: bool
    bounds: np.ndarray

    @property
    def is_cavity(self) -> bool:
        return self.depth % 2 == 1


def check_surface(surface) -> trimesh.Trimesh:
    """Check that a surface encloses a volume; return it oriented out of the solid.

    Each closed shell is oriented on its own (see :func:`analyse_shells`): a body's outer shell
    outward, a cavity's shell into the cavity.

    Raises
    ------
    MeshError
        Empty surface, NaN/inf coordinates, open boundary (not watertight), inconsistent winding,
        or a shell enclosing zero volume. Self-intersections are detected by TetGen in
        :func:`tetrahedralize`.
    """
    return _check_and_split(surface)[0]


def analyse_shells(surface) -> list[Shell]:
    """Closed shells of a surface with their nesting, orientation, volume and area.

    Parameters
    ----------
    surface : trimesh.Trimesh or (vertices, faces)

    Returns
    -------
    list of Shell
        Bodies first (by depth, then decreasing volume), each shell's ``faces`` indexing the
        triangles of :func:`check_surface`'s result.
    """
    return _check_and_split(surface)[1]


def _check_and_split(surface):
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
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(mesh.faces))
    n_shells = int(labels.max()) + 1
    if n_shells == 1:  # the common case, kept exactly as it always was
        volume = float(mesh.volume)
        if abs(volume) <= 1e-12 * mesh.scale ** 3:
            raise MeshError("surface encloses zero volume")
        reoriented = volume < 0
        if reoriented:  # consistently wound but inside-out: flip
            mesh.invert()
        shell = Shell(np.arange(len(mesh.faces)), 0, -1, abs(volume), float(mesh.area), "outer_0",
                      bool(reoriented), np.asarray(mesh.bounds, dtype=float))
        return mesh, [shell]
    return _orient_shells(mesh, labels, n_shells)


def _shell_volumes(vertices, faces, labels, n_shells):
    """Signed volume enclosed by each shell (divergence theorem), vectorised over triangles."""
    x = vertices[faces]
    per_face = np.einsum("ij,ij->i", x[:, 0], np.cross(x[:, 1], x[:, 2])) / 6.0
    return np.bincount(labels, weights=per_face, minlength=n_shells)


def winding_numbers(points, vertices, faces) -> np.ndarray:
    """Generalised winding number of each point with respect to a closed triangle surface.

    ±1 inside (sign = orientation), 0 outside, for points off the surface (Van Oosterom–Strackee
    solid angles, vectorised over triangles).
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    tri = np.asarray(vertices, dtype=float)[np.asarray(faces)]
    out = np.empty(len(points))
    for i, p in enumerate(points):  # one point per shell or seed: a handful, never per element
        a, b, c = tri[:, 0] - p, tri[:, 1] - p, tri[:, 2] - p
        la, lb, lc = (np.linalg.norm(v, axis=1) for v in (a, b, c))
        num = np.einsum("ij,ij->i", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la
               + np.einsum("ij,ij->i", c, a) * lb)
        out[i] = 2.0 * np.arctan2(num, den).sum() / (4.0 * np.pi)
    return out


def _orient_shells(mesh: trimesh.Trimesh, labels, n_shells):
    vertices = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces).copy()
    volumes = _shell_volumes(vertices, faces, labels, n_shells)
    scale3 = mesh.scale ** 3
    if (np.abs(volumes) <= 1e-12 * scale3).any():
        bad = int(np.flatnonzero(np.abs(volumes) <= 1e-12 * scale3)[0])
        raise MeshError(f"shell {bad} of {n_shells} encloses zero volume")
    members = [np.flatnonzero(labels == k) for k in range(n_shells)]
    probe = np.array([vertices[faces[m[0], 0]] for m in members])  # one vertex of each shell
    inside = np.zeros((n_shells, n_shells), dtype=bool)  # inside[i, j]: shell i lies in shell j
    for j in range(n_shells):
        w = np.abs(winding_numbers(probe, vertices, faces[members[j]]))
        inside[:, j] = w > 0.5
        inside[j, j] = False
    depth = inside.sum(axis=1)
    parent = np.array([max(np.flatnonzero(inside[i]), key=lambda j: depth[j]) if depth[i] else -1
                       for i in range(n_shells)])
    want_positive = depth % 2 == 0
    flip = (volumes > 0) != want_positive
    for k in np.flatnonzero(flip):
        faces[members[k]] = faces[members[k]][:, ::-1]
    oriented = trimesh.Trimesh(vertices, faces, process=False, validate=False)
    volumes = np.where(flip, -volumes, volumes)
    area = np.bincount(labels, weights=oriented.area_faces, minlength=n_shells)
    order = sorted(range(n_shells), key=lambda k: (depth[k] % 2, depth[k], -abs(volumes[k])))
    rank = {k: r for r, k in enumerate(order)}
    names, n_body, n_cavity = {}, 0, 0
    for k in order:
        if depth[k] % 2 == 0:
            names[k], n_body = f"outer_{n_body}", n_body + 1
        else:
            names[k], n_cavity = f"cavity_{n_cavity}", n_cavity + 1
    shells = [Shell(members[k], int(depth[k]), rank.get(int(parent[k]), -1), float(volumes[k]), float(area[k]),
                    names[k], bool(flip[k]),
                    np.array([vertices[faces[members[k]]].reshape(-1, 3).min(axis=0),
                              vertices[faces[members[k]]].reshape(-1, 3).max(axis=0)]))
              for k in order]
    return oriented, shells


def _seed_points(mesh: trimesh.Trimesh, shells: list[Shell]) -> list[tuple[str, int, np.ndarray]]:
    """A point strictly inside the region each shell bounds on its solid side (bodies) or void
    side (cavities): ``(kind, index, point)`` with kind ``"region"`` or ``"hole"``.

    The point is the midpoint between a face centroid and the first surface the ray from it
    (into the region) meets, checked by its winding-number depth.
    """
    vertices = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces)
    triangles = vertices[faces]
    normals = np.asarray(mesh.face_normals, dtype=float)
    eps = 1e-9 * mesh.scale
    seeds, n_body, n_cavity = [], 0, 0
    for shell in shells:
        sign = 1.0 if shell.is_cavity else -1.0  # into the void / into the solid
        candidates = shell.faces[np.argsort(-mesh.area_faces[shell.faces])][:16]
        for f in candidates:
            origin = triangles[f].mean(axis=0)
            direction = sign * normals[f]
            t = _first_hit(origin, direction, triangles, eps)
            if not math.isfinite(t):
                continue
            point = origin + 0.5 * t * direction
            depth = sum(abs(winding_numbers(point, vertices, faces[s.faces])[0]) > 0.5 for s in shells)
            if depth == shell.depth + 1:
                break
        else:
            raise MeshError(f"could not place a seed point inside {shell.name} (is the surface self-intersecting?)")
        if shell.is_cavity:
            seeds.append(("hole", n_cavity, point))
            n_cavity += 1
        else:
            seeds.append(("region", n_body, point))
            n_body += 1
    return seeds


def _with_region_sizes(seeds, shells, region_sizes):
    """The seeds with the regional volume bound of each body named in ``region_sizes``."""
    from .sizing import regular_tet_volume

    n_bodies = sum(not s.is_cavity for s in shells or [])
    names = [f"body_{k}" for k in range(n_bodies)]
    if seeds is None or n_bodies < 2:
        raise MeshError("region_sizes needs a surface of several bodies (disjoint or nested shells); "
                        "size a single body with max_volume or target_tets")
    unknown = sorted(set(region_sizes) - set(names))
    if unknown:
        raise MeshError(f"region_sizes names {unknown}, not bodies of this surface: {names}")
    bounds = {}
    for name, size in region_sizes.items():
        if not (isinstance(size, (int, float)) and math.isfinite(size) and size > 0):
            raise MeshError(f"region size of {name} must be a positive finite length, got {size!r}")
        bounds[int(name.split("_")[1])] = regular_tet_volume(float(size))
    return [(kind, index, point, bounds.get(index, 0.0)) if kind == "region" else (kind, index, point)
            for kind, index, point in seeds]


def estimate_cost(volume: float, *, max_volume=None, target_tets=None, n_faces: int = 0) -> dict:
    """Rough size of a tetrahedralisation before running it.

    Parameters
    ----------
    volume : float
        Enclosed volume, in (surface unit)³.
    max_volume, target_tets
        As for :func:`tetrahedralize` (``max_volume`` in the same unit³).
    n_faces : int
        Surface triangles (the coarsest mesh has at least about this many tets).

    Returns
    -------
    dict
        ``tets`` (count), ``memory_bytes`` and ``seconds`` (one core; from
        :data:`SECONDS_PER_TET` and :data:`BYTES_PER_TET`, measured on this pipeline).
    """
    if target_tets is not None:
        tets = float(target_tets)
    elif max_volume is not None:
        tets = abs(volume) / (_MEAN_TO_MAX_VOLUME * float(max_volume))
    else:
        tets = 0.0
    tets = max(tets, float(n_faces))
    return {"tets": tets, "memory_bytes": tets * BYTES_PER_TET, "seconds": tets * SECONDS_PER_TET}


def dihedral_shortfall(mesh: TetMesh, min_dihedral: float) -> str | None:
    """A sentence saying how far ``mesh`` misses the requested minimum dihedral angle, or ``None``
    if it keeps the bound (within :data:`DIHEDRAL_SLACK_DEG`)."""
    quality = mesh.quality()
    if quality.min_dihedral_deg >= float(min_dihedral) - DIHEDRAL_SLACK_DEG:
        return None
    n_below = int((mesh.dihedral_angles().min(axis=1) < float(min_dihedral)).sum())
    return (f"minimum dihedral angle {quality.min_dihedral_deg:.2f} deg is below the requested "
            f"{float(min_dihedral):g} deg in {n_below} of {mesh.n_tets} tets (TetGen enforces the "
            f"radius-edge bound; the dihedral bound is only a target of its optimisation, and slivers on "
            f"the boundary or sharp edges of the surface can stay below it)")


def tetrahedralize(surface, *, max_volume=None, target_tets=None,
                   min_dihedral=DEFAULT_MIN_DIHEDRAL_DEG, radius_edge=DEFAULT_RADIUS_EDGE,
                   units: str = "m", check: bool = True, engine: str = "tetgen",
                   region_sizes: dict | None = None) -> TetMesh:
    """Tetrahedralise a closed triangle surface (one or several shells).

    Parameters
    ----------
    surface : trimesh.Trimesh or (vertices, faces)
        Closed, consistently wound surface, coordinates in ``units``. Several closed shells are
        allowed: shells inside a body bound sealed cavities (left empty), disjoint shells bound
        separate bodies (see the module notes).
    max_volume : float, optional
        Largest tet volume in ``units``³.
    target_tets : int, optional
        Approximate tet count wanted; the maximum volume is adjusted over a few TetGen runs.
        Neither given (TetGen engine): the default density of
        :func:`~softsim.mesh.sizing.default_element_size`, at least 3 elements through the
        thinnest wall and 20 along the bounding-box diagonal.
    min_dihedral : float
        Minimum dihedral angle TetGen aims at, degrees (a target, not a guarantee: see
        :func:`dihedral_shortfall`).
    radius_edge : float
        Radius-edge ratio bound (TetGen ``-q``).
    units : {"m", "mm", "cm"}
        Length unit of the surface coordinates; the result is in metres.
    check : bool
        Run :func:`check_surface` first (default). Disable only for trusted single-shell input.
    engine : {"tetgen", "tetwild"}
        Mesher (see :class:`TetSettings`); with ``"tetwild"`` only emptiness and NaN/inf are
        checked, since open or self-intersecting surfaces are what it is for.
    region_sizes : dict, optional
        Per-body element size: ``{"body_1": 0.5}`` meshes body 1 with tets no larger than the
        regular tet of that edge (in ``units``; TetGen's regional volume bound), the other bodies
        with the global size. Needs a surface of several bodies (TetGen engine).

    Returns
    -------
    TetMesh
        Positively oriented tets, vertices in metres. One shell: all in region 0, no
        ``surfaces``. Several shells: region ``k`` named ``body_k`` per body, and ``surfaces``
        holding every shell (``outer_<k>``, ``cavity_<j>``) oriented out of the solid.

    Warns
    -----
    UserWarning
        The mesh has fewer than 2 (mean) elements through the body's thinnest wall (see
        :func:`~softsim.mesh.sizing.coarse_mesh_warning`), or ``target_tets`` was not reached.

    Raises
    ------
    MeshError
        Bad surface (see :func:`check_surface`), self-intersection, TetGen failure even with
        relaxed quality, or a tet volume that differs from the surface's signed volume (outer
        minus cavities) by more than :data:`VOLUME_TOLERANCE`.
    """
    settings = TetSettings(max_volume, target_tets, float(min_dihedral), float(radius_edge), engine)
    if settings.engine == "tetwild":
        if region_sizes:
            raise MeshError("region_sizes needs engine='tetgen'")
        return _tetrahedralize_tetwild(as_trimesh(surface), settings, units)
    try:
        if check:
            mesh, shells = _check_and_split(surface)
        else:
            mesh, shells = as_trimesh(surface), None
    except MeshError as exc:
        if "watertight" in str(exc) or "winding" in str(exc):
            raise MeshError(f"{exc}{_TETWILD_HINT}") from None
        raise
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int32)
    multi = shells is not None and len(shells) > 1
    seeds = _seed_points(mesh, shells) if multi else None
    if region_sizes:
        seeds = _with_region_sizes(seeds, shells, region_sizes)
    expected_volume = sum(s.volume for s in shells) if shells is not None else abs(float(mesh.volume))
    rays = wall_rays(mesh)
    if settings.target_tets is not None:
        nodes, tets, attributes = _mesh_to_target(vertices, faces, expected_volume, settings, seeds)
    else:
        max_volume = settings.max_volume
        if max_volume is None:  # the default density (softsim.mesh.sizing)
            max_volume = default_element_size(mesh, thickness=rays.thickness).max_volume
        nodes, tets, attributes = _run_with_retry(vertices, faces, max_volume, settings, seeds)
    coarse = coarse_mesh_warning(nodes, tets, rays, units)
    if coarse:
        warnings.warn(coarse, UserWarning, stacklevel=2)
    got = float(np.abs(signed_volumes(nodes, tets)).sum())
    if abs(got - expected_volume) > VOLUME_TOLERANCE * abs(expected_volume):
        n_cav = sum(s.is_cavity for s in shells or [])
        raise MeshError(f"tet volume {got:.9g} differs from the surface's enclosed volume {expected_volume:.9g} "
                        f"(outer shells minus {n_cav} cavities; unit^3) by "
                        f"{100 * (got / expected_volume - 1):+.3g} %: the mesh does not fill exactly the solid")
    scale = length_scale(units)
    if multi:
        n_bodies = sum(not s.is_cavity for s in shells)
        regions = np.rint(np.asarray(attributes, dtype=float).ravel()).astype(np.int64) - 1
        if regions.shape != (len(tets),) or regions.min() < 0 or regions.max() >= n_bodies:
            raise MeshError(f"TetGen returned region attributes {np.unique(regions + 1).tolist()} for "
                            f"{n_bodies} bodies (a seed point fell outside its body?)")
        result = TetMesh.from_arrays(nodes * scale, tets, regions, {k: f"body_{k}" for k in range(n_bodies)},
                                     fix_orientation=True, drop_unused=True)
    else:
        result = TetMesh.from_arrays(nodes * scale, tets, fix_orientation=True, drop_unused=True)
    if multi:
        result.surfaces = _label_boundary(result, shells, scale)
    return result


def _label_boundary(mesh: TetMesh, shells: list[Shell], scale: float) -> dict:
    """Split the mesh's boundary faces into the shells they came from (connected components,
    matched by bounding box), keeping the tets' outward orientation."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    boundary = mesh.boundary_faces()
    n = mesh.n_vertices
    rows = np.repeat(np.arange(len(boundary)), 3)
    graph = coo_matrix((np.ones(len(rows)), (rows, boundary.ravel())), shape=(len(boundary), n)).tocsr()
    # faces sharing a vertex are connected: components of the face-vertex incidence graph
    adjacency = graph @ graph.T
    n_comp, comp = connected_components(adjacency, directed=False)
    if n_comp != len(shells):
        raise MeshError(f"the mesh has {n_comp} boundary surfaces but the input has {len(shells)} shells "
                        "(a cavity was filled or shells touch)")
    tri = mesh.vertices[boundary]
    lo = np.full((n_comp, 3), np.inf)
    hi = np.full((n_comp, 3), -np.inf)
    np.minimum.at(lo, comp, tri.min(axis=1))
    np.maximum.at(hi, comp, tri.max(axis=1))
    surfaces = {}
    used = set()
    for shell in shells:
        target = shell.bounds * scale
        err = np.maximum(np.abs(lo - target[0]).max(axis=1), np.abs(hi - target[1]).max(axis=1))
        c = int(np.argmin(err))
        if c in used or err[c] > 1e-6 * max(float(np.ptp(mesh.vertices, axis=0).max()), 1e-300):
            raise MeshError(f"could not match a boundary surface of the mesh to shell {shell.name}")
        used.add(c)
        surfaces[shell.name] = boundary[comp == c]
    return surfaces


def _mesh_to_target(vertices, faces, volume, settings: TetSettings, seeds=None):
    """Rescale the maximum volume until the tet count is within TARGET_TOLERANCE of the target."""
    target = int(settings.target_tets)
    max_volume = volume / (target * _MEAN_TO_MAX_VOLUME)
    best = None
    for _ in range(_TARGET_ITERATIONS):
        nodes, tets, attributes = _run_with_retry(vertices, faces, max_volume, settings, seeds)
        error = len(tets) / target - 1.0
        if best is None or abs(error) < abs(best[0]):
            best = (error, nodes, tets, attributes)
        if abs(error) <= TARGET_TOLERANCE:
            break
        max_volume *= (len(tets) / target) ** 1.1  # count ~ 1 / max_volume
    if abs(best[0]) > TARGET_TOLERANCE:
        warnings.warn(f"target_tets={target} not reached: got {len(best[2])} tets (a surface of "
                      f"{len(faces)} triangles bounds the coarsest mesh; remesh the surface to go lower)",
                      UserWarning, stacklevel=3)
    return best[1], best[2], best[3]


def _run_with_retry(vertices, faces, max_volume, settings: TetSettings, seeds=None):
    extra = () if seeds is None else (seeds,)  # single shell: the plain five-argument call
    try:
        return _as_triple(_run_tetgen(vertices, faces, max_volume, settings.radius_edge,
                                      settings.min_dihedral_deg, *extra))
    except MeshError:
        raise
    except RuntimeError as first:
        try:
            return _as_triple(_run_tetgen(vertices, faces, max_volume, max(settings.radius_edge, RELAXED_RADIUS_EDGE),
                                          RELAXED_MIN_DIHEDRAL_DEG, *extra))
        except MeshError:
            raise
        except RuntimeError as second:
            raise MeshError(f"tetrahedraliser (TetGen) failed: {first}; retry with relaxed quality "
                            f"(radius-edge {RELAXED_RADIUS_EDGE}, no dihedral bound) failed too: {second}") from second


def _as_triple(result):
    return (*result, None) if len(result) == 2 else tuple(result)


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


def _run_tetgen(vertices, faces, max_volume, radius_edge, min_dihedral, seeds=None):
    """Run TetGen; returns ``(nodes, tets)``, or ``(nodes, tets, region attributes)`` when
    ``seeds`` (from :func:`_seed_points`) are given: holes carve cavities, regions label bodies."""
    import tetgen

    switches = f"pq{radius_edge:g}/{min_dihedral:g}"
    if any(len(seed) > 3 for seed in seeds or ()):
        switches += "a"  # the regional volume bounds of the seeds (a bound of 0: none)
    if max_volume is not None:
        switches += f"a{max_volume:.9g}"
    switches += _OPTIMISE + "zQ"  # mesh optimisation, zero-based indices, quiet
    if seeds is not None:
        switches += "A"  # region attributes
    leftovers = [Path(name) for name in _TETGEN_DEBUG_FILES if not Path(name).exists()]
    try:
        with _silenced_stdout():
            generator = tetgen.TetGen(vertices, faces)
            for kind, index, point, *bound in seeds or ():
                if kind == "hole":
                    generator.add_hole(point)
                else:
                    generator.add_region(index + 1, point, *bound)
            nodes, tets, attributes, *_ = generator.tetrahedralize(switches=switches)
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
    if seeds is not None:
        return nodes, tets, np.asarray(attributes, dtype=float).reshape(len(tets), -1)[:, 0]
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
