"""`TetMesh`: the one mesh type of the simulator.

Vertices are in metres (float64), tetrahedra are vertex-index quadruples with positive
orientation: ``det[x1-x0, x2-x0, x3-x0] > 0`` (linear tets, ``order == 1``), or 10-node quadratic
tets (``order == 2``) in VTK_QUADRATIC_TETRA order: the four corners, then the nodes on the edges
(0,1), (1,2), (0,2), (0,3), (1,3), (2,3) (:mod:`softsim.mesh.shape_functions`); their corners
are ``tets[:, :4]``, and :func:`~softsim.mesh.quadratic.to_quadratic` makes them from a linear
mesh. Geometry (volumes, edges, boundary faces, quality, boxes) works on both: the corner
tetrahedra give the topology, every node the positions. Every tetrahedron carries an integer region
label, used to assign per-region materials (e.g. the inchworm's stiff grid vs its soft ends).
Named boundary face sets (``surfaces``, e.g. a sealed cavity's wall ``"cavity_0"``) mark parts
of the boundary for loads such as a pressure.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import MeshError
from .shape_functions import CUBIC_RULE, TET10_EDGE_NODE, TET10_FLIP, jacobian_determinants, straight_midpoints

# Local faces of a tet, ordered so that their normals point out of a positive tet.
_TET_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
_TET_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])


def signed_volumes(vertices: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Signed volume of every (corner) tetrahedron (positive for positive orientation), in m³;
    for 10-node tets the volume of the straight tet through their corners."""
    x = vertices[np.asarray(tets)[:, :4]]
    d = x[:, 1:] - x[:, :1]  # (m, 3 edges, 3 coords)
    return np.einsum("ij,ij->i", d[:, 0], np.cross(d[:, 1], d[:, 2])) / 6.0


@dataclass
class TetMesh:
    """A tetrahedral volume mesh.

    Parameters
    ----------
    vertices : (n, 3) float array
        Rest positions in metres.
    tets : (m, 4) or (m, 10) int array
        Vertex indices of each tetrahedron, positively oriented: 4 corners (linear), or 4
        corners and 6 mid-edge nodes in VTK_QUADRATIC_TETRA order (quadratic; a curved one
        must have ``det J > 0`` at :data:`~softsim.mesh.shape_functions.JACOBIAN_CHECK_POINTS`).
    regions : (m,) int array, optional
        Region label of each tetrahedron (default all 0).
    region_names : dict[int, str], optional
        Human-readable names of the labels, e.g. ``{0: "ends", 1: "grid"}``.
    surfaces : dict[str, (k, 3) int array], optional
        Named sets of boundary triangles (corner vertex indices), oriented out of the solid; for a
        cavity (``"cavity_<j>"``) that is *into* the cavity (a quadratic mesh's 6-node triangles:
        :meth:`quadratic_triangles`). Filled by
        :func:`~softsim.mesh.tetrahedralize.tetrahedralize` for multi-shell surfaces.

    Raises
    ------
    MeshError
        On wrong shapes, non-finite coordinates, out-of-range indices, or inverted/degenerate
        tetrahedra (a curved quadratic tet with ``det J <= 0`` at a check point included; use :meth:`from_arrays` with ``fix_orientation=True`` to repair inverted ones).

    Examples
    --------
    >>> import numpy as np
    >>> from softsim import TetMesh, box_mesh
    >>> mesh = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))   # two cells of six tets
    >>> mesh.n_vertices, mesh.n_tets
    (12, 12)
    >>> print(f"volume {mesh.volumes().sum() * 1e6:.3f} cm^3")
    volume 2.000 cm^3
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]) * 1e-2   # 1 cm edges
    >>> tet = TetMesh(corners, np.array([[0, 1, 2, 3]]))
    >>> print(f"{tet.volumes()[0] * 1e6:.4f} cm^3")
    0.1667 cm^3
    >>> TetMesh(corners, np.array([[0, 2, 1, 3]]))
    Traceback (most recent call last):
    ...
    softsim.errors.MeshError: 1 inverted tetrahedra (negative volume), first: tet 0; load with fix_orientation=True to repair
    """

    vertices: np.ndarray
    tets: np.ndarray
    regions: np.ndarray | None = None
    region_names: dict = field(default_factory=dict)
    surfaces: dict = field(default_factory=dict)

    def __post_init__(self):
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float64)
        self.tets = np.ascontiguousarray(self.tets, dtype=np.int64)
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3:
            raise MeshError(f"vertices must have shape (n, 3), got {self.vertices.shape}")
        if self.tets.ndim != 2 or self.tets.shape[1] not in (4, 10):
            raise MeshError(f"tets must have shape (m, 4) (linear) or (m, 10) (quadratic), got {self.tets.shape}")
        if len(self.tets) == 0:
            raise MeshError("mesh has no tetrahedra")
        if not np.all(np.isfinite(self.vertices)):
            bad = np.flatnonzero(~np.all(np.isfinite(self.vertices), axis=1))
            raise MeshError(f"{len(bad)} vertices have NaN/inf coordinates (first: vertex {bad[0]})")
        if self.tets.min() < 0 or self.tets.max() >= len(self.vertices):
            raise MeshError(f"tet vertex indices out of range [0, {len(self.vertices)})")
        if self.regions is None:
            self.regions = np.zeros(len(self.tets), dtype=np.int32)
        self.regions = np.ascontiguousarray(self.regions, dtype=np.int32)
        if self.regions.shape != (len(self.tets),):
            raise MeshError(f"regions must have shape ({len(self.tets)},), got {self.regions.shape}")
        vol = signed_volumes(self.vertices, self.tets)
        scale = max(float(np.ptp(self.vertices, axis=0).max()), 1e-300) ** 3
        degenerate = np.abs(vol) <= 1e-14 * scale
        if degenerate.any():
            raise MeshError(f"{int(degenerate.sum())} zero-volume (degenerate) tetrahedra, "
                            f"first: tet {int(np.flatnonzero(degenerate)[0])}")
        if (vol < 0).any():
            raise MeshError(f"{int((vol < 0).sum())} inverted tetrahedra (negative volume), first: tet "
                            f"{int(np.flatnonzero(vol < 0)[0])}; load with fix_orientation=True to repair")
        if self.order == 2:
            self._check_quadratic(vol)
        surfaces = {}
        for name, tris in dict(self.surfaces or {}).items():
            tris = np.ascontiguousarray(tris, dtype=np.int64).reshape(-1, 3)
            if len(tris) and (tris.min() < 0 or tris.max() >= len(self.vertices)):
                raise MeshError(f"surface {name!r} has vertex indices out of range [0, {len(self.vertices)})")
            surfaces[str(name)] = tris
        self.surfaces = surfaces

    def _check_quadratic(self, corner_volumes):
        """A 10-node tet must not share a node between its corners and edges, and a curved one must
        have ``det J > 0`` at every check point."""
        nodes = np.sort(self.tets, axis=1)
        if (nodes[:, 1:] == nodes[:, :-1]).any():
            bad = np.flatnonzero((nodes[:, 1:] == nodes[:, :-1]).any(axis=1))
            raise MeshError(f"{len(bad)} quadratic tetrahedra use a node twice, first: tet {int(bad[0])}")
        x = self.vertices[self.tets]
        offset = np.abs(x[:, 4:] - straight_midpoints(x[:, :4])).max(axis=(1, 2))
        curved = np.flatnonzero(offset > 1e-12 * max(float(np.ptp(self.vertices, axis=0).max()), 1e-300))
        if len(curved):
            det = jacobian_determinants(x[curved]).min(axis=1)
            bad = det <= 1e-3 * 6.0 * corner_volumes[curved]
            if bad.any():
                raise MeshError(f"{int(bad.sum())} curved quadratic tetrahedra are inverted or nearly so (det J at a "
                                f"check point below 1e-3 of the straight tet's), first: tet {int(curved[bad][0])}; "
                                "move its mid-edge nodes back towards the edge midpoints")

    @classmethod
    def from_arrays(cls, vertices, tets, regions=None, region_names=None, fix_orientation=False,
                    drop_unused=False, surfaces=None) -> "TetMesh":
        """Build a mesh, optionally flipping inverted tets and dropping unreferenced vertices
        (``surfaces`` are renumbered with the vertices; a surface vertex no tet uses is an error)."""
        vertices = np.asarray(vertices, dtype=np.float64)
        tets = np.array(tets, dtype=np.int64)
        surfaces = {k: np.asarray(v, dtype=np.int64).reshape(-1, 3) for k, v in dict(surfaces or {}).items()}
        indices_valid = (tets.ndim == 2 and tets.shape[1] in (4, 10) and len(tets) > 0 and vertices.ndim == 2
                         and vertices.shape[1:] == (3,) and 0 <= tets.min() and tets.max() < len(vertices))
        if not indices_valid:  # let the constructor name the problem
            return cls(vertices, tets, regions, dict(region_names or {}), surfaces)
        if fix_orientation:
            neg = signed_volumes(vertices, tets) < 0
            tets[neg] = tets[neg][:, TET10_FLIP[:tets.shape[1]]]  # swap corners 1, 2 (and their edges)
        if drop_unused:
            used = np.unique(tets)
            remap = -np.ones(len(vertices), dtype=np.int64)
            remap[used] = np.arange(len(used))
            for name, tris in surfaces.items():
                if len(tris) and (tris.min() < 0 or tris.max() >= len(vertices) or (remap[tris] < 0).any()):
                    raise MeshError(f"surface {name!r} uses vertices that no tetrahedron uses")
                surfaces[name] = remap[tris]
            vertices, tets = vertices[used], remap[tets]
        return cls(vertices, tets, regions, dict(region_names or {}), surfaces)

    # ------------------------------------------------------------------ geometry
    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_tets(self) -> int:
        return len(self.tets)

    @property
    def order(self) -> int:
        """Polynomial order of the elements: 1 (4-node tets) or 2 (10-node tets)."""
        return 1 if self.tets.shape[1] == 4 else 2

    @property
    def corner_tets(self) -> np.ndarray:
        """The corners of every tet, (m, 4) (the tets themselves for a linear mesh)."""
        return self.tets[:, :4]

    def corner_vertices(self) -> np.ndarray:
        """Indices of the vertices that are a corner of some tet (all of them for a linear mesh)."""
        return np.arange(self.n_vertices) if self.order == 1 else np.unique(self.corner_tets)

    def volumes(self) -> np.ndarray:
        """Volume of each tetrahedron in m³ (exact for curved 10-node tets: ``det J`` is a cubic,
        integrated with :data:`~softsim.mesh.shape_functions.CUBIC_RULE`)."""
        vol = signed_volumes(self.vertices, self.tets)
        if self.order == 2:
            x = self.vertices[self.tets]
            curved = np.flatnonzero(np.abs(x[:, 4:] - straight_midpoints(x[:, :4])).max(axis=(1, 2)) > 0)
            if len(curved):
                points, weights = CUBIC_RULE
                vol[curved] = jacobian_determinants(x[curved], points) @ weights / 6.0
        return vol

    def total_volume(self) -> float:
        """Total volume in m³."""
        return float(self.volumes().sum())

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` corners of the axis-aligned bounding box of the rest positions."""
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def edges(self) -> np.ndarray:
        """Unique undirected edges between corners (sorted pairs, lexicographic), shape (e, 2)."""
        e = np.sort(self.corner_tets[:, _TET_EDGES].reshape(-1, 2), axis=1)
        return np.unique(e, axis=0)

    def edge_nodes(self, pairs) -> np.ndarray:
        """The mid-edge node of each corner pair of a quadratic mesh.

        Parameters
        ----------
        pairs : (k, 2) int array
            Corner vertex indices, either order.

        Returns
        -------
        (k,) int array

        Raises
        ------
        MeshError
            On a linear mesh, or for a pair that is no edge of the mesh.
        """
        if self.order != 2:
            raise MeshError("edge_nodes needs a quadratic mesh (order 2); this one is linear")
        pairs = np.sort(np.asarray(pairs, dtype=np.int64).reshape(-1, 2), axis=1)
        local = np.array([[i, j] for i in range(4) for j in range(i + 1, 4)])
        ends = np.sort(self.tets[:, local].reshape(-1, 2), axis=1)
        mids = self.tets[:, TET10_EDGE_NODE[local[:, 0], local[:, 1]]].ravel()
        n = np.int64(max(self.n_vertices, 1))
        keys, first = np.unique(ends[:, 0] * n + ends[:, 1], return_index=True)
        want = pairs[:, 0] * n + pairs[:, 1]
        at = np.clip(np.searchsorted(keys, want), 0, len(keys) - 1)
        missing = keys[at] != want
        if missing.any():
            raise MeshError(f"{int(missing.sum())} vertex pairs are no edge of the mesh, first: "
                            f"{pairs[np.flatnonzero(missing)[0]].tolist()}")
        return mids[first[at]]

    def quadratic_triangles(self, triangles) -> np.ndarray:
        """6-node triangles (VTK_QUADRATIC_TRIANGLE order: corners a, b, c, then the nodes on
        (a,b), (b,c), (c,a)) for corner triangles (k, 3) of a quadratic mesh, shape (k, 6)."""
        tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
        mids = self.edge_nodes(np.stack([tri, np.roll(tri, -1, axis=1)], axis=2).reshape(-1, 2)).reshape(-1, 3)
        return np.hstack([tri, mids])

    def _boundary_mask(self):
        faces = self.corner_tets[:, _TET_FACES].reshape(-1, 3)
        key = np.sort(faces, axis=1)
        n = np.int64(max(self.n_vertices, 1))
        if n < 2 ** 21:  # one int64 per face: a 1-D unique, much faster than unique(axis=0)
            key = (key[:, 0] * n + key[:, 1]) * n + key[:, 2]
            _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
        else:
            _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        return counts[inverse.ravel()] == 1

    def boundary_faces(self) -> np.ndarray:
        """Boundary triangles (faces used by exactly one tet; corner vertices), outward oriented,
        shape (f, 3). See :meth:`boundary_faces_quadratic` for a quadratic mesh's 6-node ones."""
        return self.corner_tets[:, _TET_FACES].reshape(-1, 3)[self._boundary_mask()]

    def boundary_faces_quadratic(self) -> np.ndarray:
        """The boundary triangles of a quadratic mesh as 6-node triangles (corners as
        :meth:`boundary_faces`, then the nodes on their edges (a,b), (b,c), (c,a)), shape (f, 6)."""
        if self.order != 2:
            raise MeshError("boundary_faces_quadratic needs a quadratic mesh (order 2); this one is linear")
        a, b = _TET_FACES, np.roll(_TET_FACES, -1, axis=1)
        local = np.hstack([_TET_FACES, TET10_EDGE_NODE[a, b]])  # (4 faces, 6 local nodes)
        return self.tets[:, local].reshape(-1, 6)[self._boundary_mask()]

    def boundary_vertices(self) -> np.ndarray:
        """Indices of the vertices on the boundary surface (mid-edge nodes included)."""
        return np.unique(self.boundary_faces() if self.order == 1 else self.boundary_faces_quadratic())

    def select_box(self, lo, hi) -> np.ndarray:
        """Indices of vertices whose rest position lies in the box ``[lo, hi]`` (inclusive, like
        SOFA's BoxROI); every node counts, a quadratic mesh's mid-edge nodes included."""
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        inside = np.all((self.vertices >= lo) & (self.vertices <= hi), axis=1)
        return np.flatnonzero(inside)

    def surface_area(self, name: str) -> float:
        """Area of the named boundary face set, in m² (of its flat corner triangles)."""
        x = self.vertices[self._surface(name)]
        return float(0.5 * np.linalg.norm(np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), axis=1).sum())

    def surface_enclosed_volume(self, name: str) -> float:
        """Volume enclosed by a closed named face set, in m³, positive for a cavity wall (its
        triangles point into the enclosed region) and negative for an outer shell (of its flat
        corner triangles)."""
        x = self.vertices[self._surface(name)]
        return float(-np.einsum("ij,ij->i", x[:, 0], np.cross(x[:, 1], x[:, 2])).sum() / 6.0)

    def _surface(self, name: str) -> np.ndarray:
        if name not in self.surfaces:
            raise MeshError(f"no surface named {name!r}; the mesh has {sorted(self.surfaces) or 'none'}")
        return self.surfaces[name]

    def dihedral_angles(self) -> np.ndarray:
        """The six dihedral angles of every (corner) tet, degrees, shape (m, 6)."""
        x = self.vertices[self.corner_tets]
        f = x[:, _TET_FACES]  # (m, 4, 3, 3); normals outward for positive tets
        n = np.cross(f[:, :, 1] - f[:, :, 0], f[:, :, 2] - f[:, :, 0])
        nu = n / np.maximum(np.linalg.norm(n, axis=2), 1e-300)[..., None]
        ii, jj = np.triu_indices(4, 1)  # the edge shared by faces i, j: angle pi - angle(n_i, n_j)
        cosang = np.clip(np.einsum("mkc,mkc->mk", nu[:, ii], nu[:, jj]), -1, 1)
        return np.degrees(np.pi - np.arccos(cosang))

    def quality(self) -> "MeshQuality":
        """Quality report of the tetrahedra (see :class:`MeshQuality`)."""
        return MeshQuality.of(self)

    def copy(self) -> "TetMesh":
        return TetMesh(self.vertices.copy(), self.tets.copy(), self.regions.copy(), dict(self.region_names),
                       {k: v.copy() for k, v in self.surfaces.items()})

    def scaled(self, factor: float) -> "TetMesh":
        """A copy with coordinates multiplied by ``factor``."""
        return TetMesh(self.vertices * factor, self.tets.copy(), self.regions.copy(), dict(self.region_names),
                       {k: v.copy() for k, v in self.surfaces.items()})

    def __repr__(self):
        lo, hi = self.bounding_box()
        kind = "" if self.order == 1 else " quadratic"
        return (f"TetMesh({self.n_vertices} vertices, {self.n_tets}{kind} tets, regions={sorted(set(self.regions.tolist()))}, "
                f"bbox={np.round(lo, 6).tolist()}..{np.round(hi, 6).tolist()} m)")


@dataclass
class MeshQuality:
    """Quality figures of a tet mesh. Angles in degrees, volumes in m³.

    ``aspect_ratio`` is the longest edge over the smallest altitude of each tet's faces
    (radius-free measure; 1.22 for a regular tet). Quadratic tets are measured by their corners.
    """

    n_tets: int
    min_dihedral_deg: float
    max_dihedral_deg: float
    max_aspect_ratio: float
    mean_aspect_ratio: float
    min_volume: float
    max_volume: float
    n_inverted: int
    n_degenerate: int

    @classmethod
    def of(cls, mesh: TetMesh) -> "MeshQuality":
        x = mesh.vertices[mesh.corner_tets]
        vol = signed_volumes(mesh.vertices, mesh.corner_tets)
        f = x[:, _TET_FACES]  # (m, 4, 3, 3)
        area2 = np.linalg.norm(np.cross(f[:, :, 1] - f[:, :, 0], f[:, :, 2] - f[:, :, 0]), axis=2)
        dihedral = mesh.dihedral_angles()
        edges = x[:, _TET_EDGES[:, 1]] - x[:, _TET_EDGES[:, 0]]
        longest = np.linalg.norm(edges, axis=2).max(axis=1)
        altitude = 3.0 * np.abs(vol)[:, None] / np.maximum(area2 / 2.0, 1e-300)
        aspect = longest / np.maximum(altitude.min(axis=1), 1e-300)
        scale = max(float(np.ptp(mesh.vertices, axis=0).max()), 1e-300) ** 3
        return cls(
            n_tets=mesh.n_tets,
            min_dihedral_deg=float(dihedral.min()),
            max_dihedral_deg=float(dihedral.max()),
            max_aspect_ratio=float(aspect.max()),
            mean_aspect_ratio=float(aspect.mean()),
            min_volume=float(vol.min()),
            max_volume=float(vol.max()),
            n_inverted=int((vol < 0).sum()),
            n_degenerate=int((np.abs(vol) <= 1e-14 * scale).sum()),
        )

    def summary(self, length_unit: str = "mm") -> str:
        """Readable multi-line report; volumes shown in ``length_unit``³."""
        s = {"m": 1.0, "mm": 1e3, "cm": 1e2}[length_unit] ** 3
        return (f"tets: {self.n_tets}\n"
                f"dihedral angle: min {self.min_dihedral_deg:.2f} deg, max {self.max_dihedral_deg:.2f} deg\n"
                f"aspect ratio: max {self.max_aspect_ratio:.2f}, mean {self.mean_aspect_ratio:.2f}\n"
                f"tet volume: min {self.min_volume * s:.4g} {length_unit}^3, max {self.max_volume * s:.4g} {length_unit}^3\n"
                f"inverted: {self.n_inverted}, degenerate: {self.n_degenerate}")
