"""Cavity surfaces: the closed oriented triangle surface of a pressurised cavity and its volume.

A :class:`CavitySurface` is a set of boundary triangles of a body's mesh that encloses a cavity,
with the body's outward orientation (normals out of the solid, i.e. *into* the cavity, as
:func:`~softsim.mesh.tetrahedralize.tetrahedralize` labels ``mesh.surfaces["cavity_<j>"]``). An
open cavity (a chamber whose inlet is a hole in the wall) is closed by a *fan* of triangles per
hole, from each edge of the hole's rim to a centre point: the mean of the rim vertices (the lid
moves with the rim; the pressure on the lid is carried by the rim, as a cap glued on an inlet), or
a fixed point in space (a lid on a symmetry plane through that point: with the point on the
plane the lid's force on the rim is normal to the plane).

The enclosed volume of the closed surface over its points P (the surface's mesh vertices, then
one centre per hole) is

    V(x) = −(1/6) Σ_f (P_a − o) · ((P_b − o) × (P_c − o)),   P = M x + q,

(the sign because the triangles point into the cavity; o the rest centroid, which changes nothing
for a closed surface but keeps round-off relative to the cavity's size; M averages the rim
vertices into each moving centre, q holds the fixed centres). V is a cubic polynomial of the
positions, and its derivatives are exact:

- gradient: ∂V/∂P_a = −(1/6) Σ_{f ∋ a} (P_b − o) × (P_c − o) (b, c the next corners of f), then
  ∂V/∂x = Mᵀ ∂V/∂P;
- Hessian: ∂²V/∂P_a∂P_b = (1/6) [P_c − o]ₓ for the corners (a, b, c) of a face in cyclic order
  (the cross-product matrix, ``[v]ₓ w = v × w``), zero blocks on the diagonal. The Hessian is kept
  as a sparse per-face form: each triangle's 9×9 block couples its three points only, mapped to
  vertices through M (a moving centre couples the rim's vertices with each other, so a hole of
  R rim vertices adds a dense 3R × 3R block; closed cavities have none). No dense block of all
  cavity dofs is ever formed: the pattern has O(faces) entries, and the exact Hessian, linear in
  the positions, is one precomputed sparse matrix applied to them (O(faces) work); the
  projected one (per-face 9×9 eigen-decompositions) is summed through the same sparse maps.

Constructors: :meth:`CavitySurface.from_mesh` (a labelled surface of the mesh),
:meth:`CavitySurface.from_faces` (boundary triangles by vertex indices),
:meth:`CavitySurface.from_box` (the boundary triangles inside a box),
:meth:`CavitySurface.from_surface` (an STL/OBJ of the cavity wall matched to the mesh's boundary).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import ActuationError, MeshError

#: Largest distance, relative to the mesh's bounding-box diagonal, between a vertex of a user
#: surface and the mesh vertex it is matched to (:meth:`CavitySurface.from_surface`).
MATCH_TOLERANCE = 1e-6

# cyclic successor of each corner: (a, b, c) -> b, c, a
_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def _cross(a, b):
    """Row-wise cross product of (n, 3) arrays (np.cross's axis handling costs more than the
    arithmetic for the few hundred rows of a cavity wall)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _sign_of_pair(alpha, beta):
    """+1 if (alpha, beta, gamma) is a cyclic order of (0, 1, 2), −1 if anticyclic, 0 if alpha == beta."""
    return np.where(alpha == beta, 0, np.where(_NEXT[alpha] == beta, 1, -1))


class CavitySurface:
    """The closed oriented surface of a cavity over a body's vertices.

    Parameters
    ----------
    rest_vertices : (n, 3) array
        Rest positions of all the mesh's vertices, m (the surface uses some of them).
    triangles : (f, 3) int array
        Mesh vertex indices of the cavity's wall triangles, oriented out of the solid (into the
        cavity). Triangles must form an orientable manifold surface; its holes (boundary loops)
        are closed by fans (see ``hole_centres``).
    hole_centres : "rim_mean" or (3,) array or list of those
        Centre of each hole's fan: ``"rim_mean"`` (default: the mean of the rim's vertices,
        moving with them) or a fixed point in m (one for all holes or one per hole, in the order
        of :attr:`holes`).
    name : str
        Used in error messages.

    Attributes
    ----------
    vertices : (k,) int array
        The mesh vertices the surface uses (sorted); ``dofs`` their 3 k dofs.
    holes : list of int arrays
        Each hole's rim, as mesh vertex indices in the order of the surface's boundary edges.
    rest_volume : float
        Enclosed volume at rest, m³.

    Raises
    ------
    MeshError
        Empty or degenerate input, a non-manifold or inconsistently oriented surface (naming the
        edges), a vertex index out of range.
    """

    def __init__(self, rest_vertices, triangles, hole_centres="rim_mean", name="cavity"):
        self.name = str(name)
        rest = np.asarray(rest_vertices, dtype=float)
        tris = np.asarray(triangles)
        if tris.ndim != 2 or tris.shape[1] != 3 or len(tris) == 0:
            raise MeshError(f"{self.name}: a cavity surface needs (f, 3) triangles, got shape {tris.shape}")
        if tris.dtype.kind not in "iu":
            raise MeshError(f"{self.name}: triangle vertex indices must be integers, got {tris.dtype}")
        tris = tris.astype(np.int64)
        if rest.ndim != 2 or rest.shape[1] != 3:
            raise MeshError(f"{self.name}: rest vertices must be (n, 3), got shape {rest.shape}")
        if tris.min() < 0 or tris.max() >= len(rest):
            raise MeshError(f"{self.name}: triangle vertex indices must lie in [0, {len(rest)}), got "
                            f"[{tris.min()}, {tris.max()}]")
        if np.any((tris[:, 0] == tris[:, 1]) | (tris[:, 1] == tris[:, 2]) | (tris[:, 0] == tris[:, 2])):
            raise MeshError(f"{self.name}: a triangle repeats a vertex")
        self.n_mesh_vertices = len(rest)
        self.triangles = tris
        self.holes = _boundary_loops(tris, self.name)
        self.vertices = np.unique(tris)
        local = -np.ones(len(rest), dtype=np.int64)
        local[self.vertices] = np.arange(len(self.vertices))
        k = len(self.vertices)
        self.dofs = (3 * self.vertices[:, None] + np.arange(3)).ravel()
        centres = self._centres(hole_centres)
        # points: the surface's vertices (local order), then one centre per hole.
        # P = M x_local + q (M: identity on vertices, rim averages for moving centres)
        rows, cols, vals = [np.arange(k)], [np.arange(k)], [np.ones(k)]
        offsets = np.zeros((k + len(self.holes), 3))
        fans = []
        for h, (rim, centre) in enumerate(zip(self.holes, centres)):
            p = k + h
            if centre is None:
                rows.append(np.full(len(rim), p))
                cols.append(local[rim])
                vals.append(np.full(len(rim), 1.0 / len(rim)))
            else:
                offsets[p] = centre
            a = local[rim]
            # the rim follows the boundary edges a_i -> a_{i+1} of the (cavity-pointing) wall;
            # the closing triangle holds that edge reversed: (centre, a_{i+1}, a_i)
            fans.append(np.column_stack([np.full(len(a), p), np.roll(a, -1), a]))
        self._M = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                shape=(k + len(self.holes), k))
        self._q = offsets
        self._MT = self._M.T.tocsr()
        self._identity = len(self.holes) == 0            # no lids: the points are the vertices
        self.point_triangles = np.vstack([local[tris]] + fans)   # (F, 3) point indices
        self.n_points = k + len(self.holes)
        self.origin = rest[self.vertices].mean(axis=0)
        self._build_hessian_table()
        self.rest_volume = self.volume(rest)
        self.rest_area = float(self.wall_area(rest))
        if not np.isfinite(self.rest_volume):
            raise MeshError(f"{self.name}: the enclosed volume is not finite")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_mesh(cls, mesh, name="cavity_0", hole_centres="rim_mean") -> "CavitySurface":
        """The labelled boundary face set ``mesh.surfaces[name]`` (e.g. a sealed cavity meshed by
        :func:`~softsim.mesh.tetrahedralize.tetrahedralize`)."""
        if name not in mesh.surfaces:
            raise MeshError(f"the mesh has no surface named {name!r} (it has {sorted(mesh.surfaces) or 'none'}); "
                            "mesh a surface with an inner shell, or give the cavity's faces")
        return cls(mesh.vertices, mesh.surfaces[name], hole_centres, name)

    @classmethod
    def from_faces(cls, mesh, faces, hole_centres="rim_mean", name="cavity") -> "CavitySurface":
        """Boundary triangles of ``mesh`` given by vertex indices (any winding): each must be a
        boundary face of the mesh, and takes the mesh's outward orientation."""
        faces = np.asarray(faces)
        if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
            raise MeshError(f"{name}: faces must be a non-empty (f, 3) array, got shape {faces.shape}")
        return cls(mesh.vertices, _as_boundary_faces(mesh, faces.astype(np.int64), name), hole_centres, name)

    @classmethod
    def from_box(cls, mesh, lo, hi, hole_centres="rim_mean", name="cavity") -> "CavitySurface":
        """The boundary triangles of ``mesh`` whose three vertices lie in the box ``[lo, hi]`` (m,
        inclusive) at rest — e.g. the walls of a chamber open to an inlet."""
        inside = np.zeros(mesh.n_vertices, bool)
        inside[mesh.select_box(lo, hi)] = True
        boundary = mesh.boundary_faces()
        faces = boundary[inside[boundary].all(axis=1)]
        if len(faces) == 0:
            raise MeshError(f"{name}: no boundary triangle of the mesh lies in the box "
                            f"{np.round(np.asarray(lo, float) * 1e3, 4).tolist()} - "
                            f"{np.round(np.asarray(hi, float) * 1e3, 4).tolist()} mm")
        return cls(mesh.vertices, faces, hole_centres, name)

    @classmethod
    def from_surface(cls, mesh, surface, units="mm", tolerance=MATCH_TOLERANCE, hole_centres="rim_mean",
                     name="cavity") -> "CavitySurface":
        """A surface of the cavity wall given separately (an STL/OBJ path, a ``trimesh.Trimesh`` or
        ``(vertices, faces)`` in ``units``), matched to the mesh's boundary faces: each of its
        vertices to a mesh vertex within ``tolerance`` × the mesh's bounding-box diagonal, each of
        its triangles to a boundary face of the mesh (the mesh's orientation is kept, whatever the
        file's winding; a surface whose triangles point into the solid, e.g. an inside-out one, is
        repaired with a ``UserWarning`` that says how many were flipped).

        Raises
        ------
        MeshError
            Naming the surface's vertices that match no mesh vertex, or its triangles that are no
            boundary face of the mesh (index and centroid in mm).
        """
        from scipy.spatial import cKDTree

        from ..units import length_scale
        if isinstance(surface, (str, bytes)) or hasattr(surface, "__fspath__"):
            from ..mesh import load_surface
            surface = load_surface(surface)
        if hasattr(surface, "vertices") and hasattr(surface, "faces"):
            verts, faces = np.asarray(surface.vertices, float), np.asarray(surface.faces)
        else:
            verts, faces = (np.asarray(a) for a in surface)
            verts = verts.astype(float)
        verts = verts * length_scale(units)
        if verts.ndim != 2 or verts.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
            raise MeshError(f"{name}: the surface needs (n, 3) vertices and (f, 3) faces, got shapes "
                            f"{verts.shape} and {faces.shape}")
        lo, hi = mesh.bounding_box()
        tol = float(tolerance) * float(np.linalg.norm(hi - lo))
        dist, nearest = cKDTree(mesh.vertices).query(verts)
        far = np.flatnonzero(dist > tol)
        if len(far):
            shown = "; ".join(f"vertex {i} at {np.round(verts[i] * 1e3, 4).tolist()} mm "
                              f"({dist[i] * 1e3:.3g} mm away)" for i in far[:5])
            raise MeshError(f"{name}: {len(far)} of {len(verts)} surface vertices match no mesh vertex within "
                            f"{tol * 1e3:.3g} mm: {shown}{' ...' if len(far) > 5 else ''}")
        given = nearest[faces.astype(np.int64)]
        oriented = _as_boundary_faces(mesh, given, name, verts[faces])
        _warn_of_reversed_winding(given, oriented, name)
        return cls(mesh.vertices, oriented, hole_centres, name)

    # ------------------------------------------------------------------ values
    def points(self, x) -> np.ndarray:
        """Positions of the surface's points (its vertices, then the hole centres), (P, 3) m."""
        xv = np.asarray(x, float)[self.vertices]
        return xv if self._identity else self._M @ xv + self._q

    def volume(self, x) -> float:
        """Enclosed volume at positions ``x`` (n, 3), m³ (positive for a cavity)."""
        P = self.points(x) - self.origin
        a, b, c = (P[self.point_triangles[:, i]] for i in range(3))
        return float(-np.einsum("ij,ij->", a, _cross(b, c)) / 6.0)

    def wall_area(self, x) -> float:
        """Area of the wall triangles (the lids excluded) at positions ``x``, m²."""
        p = np.asarray(x, float)[self.triangles]
        return float(0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum())

    def gradient(self, x):
        """``(dofs, values)``: ∂V/∂x in m² on :attr:`dofs`."""
        P = self.points(x) - self.origin
        t = self.point_triangles
        a, b, c = P[t[:, 0]], P[t[:, 1]], P[t[:, 2]]
        g = np.stack([_cross(b, c), _cross(c, a), _cross(a, b)], axis=1) * (-1.0 / 6.0)   # (F, 3 corners, 3)
        gP = np.zeros((self.n_points, 3))
        for axis in range(3):
            gP[:, axis] = np.bincount(t.ravel(), g[:, :, axis].ravel(), minlength=self.n_points)
        return self.dofs, (gP if self._identity else self._MT @ gP).ravel()

    # ------------------------------------------------------------------ Hessian (sparse per-face form)
    def _build_hessian_table(self):
        """The sparse linear maps from the faces' 9×9 point blocks to the upper-triangle entries of
        the vertex Hessian, in two stages so that no hole's rim is expanded more than once:

        1. ``_S1`` sums the blocks of all faces into 3×3 blocks per ordered pair of points
           (p_a, p_b) — a hole's centre with itself is one pair, however many fan triangles;
        2. ``_S2`` maps each point pair to the vertex pairs (u, v) that carry the points (weights
           w_u w_v of M), keeping the entries with row ≤ column.

        The exact Hessian is linear in the points, H_f[α i, β j] = −s(α, β) ε_ijk (P_γ − o)_k / 6
        (s = +1 for (α, β) in cyclic order, −1 anticyclic; the minus because the triangles point
        into the cavity; non-zero only for α ≠ β and i ≠ j; γ the third corner, k the third
        axis), so it is one precomputed sparse matrix ``_L`` applied to the points."""
        M = self._M.tocsr()
        NP, F = self.n_points, len(self.point_triangles)
        deg = np.diff(M.indptr)
        # (α, i, β, j) in the row-major order of a face's 9×9 block
        al, i, be, j = (a.ravel() for a in np.meshgrid(np.arange(3), np.arange(3), np.arange(3), np.arange(3),
                                                        indexing="ij"))
        # stage 1: face entries (f, α, i, β, j) -> point-pair entries (pair, i, j)
        pa = self.point_triangles[:, al]                               # (F, 81)
        pb = self.point_triangles[:, be]
        pair_keys, pair = np.unique((pa * NP + pb).ravel(), return_inverse=True)
        n_pairs = len(pair_keys)
        rows1 = pair.ravel() * 9 + np.tile(i * 3 + j, F)
        self._S1 = sp.csr_matrix((np.ones(F * 81), (rows1, np.arange(F * 81))), shape=(n_pairs * 9, F * 81))
        # stage 2: point pairs -> vertex pairs (the supports of the two points), upper triangle
        qa, qb = pair_keys // NP, pair_keys % NP
        n = deg[qa] * deg[qb]
        item = np.repeat(np.arange(n_pairs), n)
        k = np.arange(len(item)) - np.repeat(np.cumsum(n) - n, n)
        nb = deg[qb][item]
        ia = M.indptr[qa[item]] + k // nb
        ib = M.indptr[qb[item]] + k % nb
        u, v, w = self.vertices[M.indices[ia]], self.vertices[M.indices[ib]], M.data[ia] * M.data[ib]
        i_ax, j_ax = np.repeat(np.arange(3), 3), np.tile(np.arange(3), 3)
        rows = (3 * u[:, None] + i_ax).ravel()
        cols = (3 * v[:, None] + j_ax).ravel()
        src = (item[:, None] * 9 + i_ax * 3 + j_ax).ravel()
        weight = np.repeat(w, 9)
        keep = rows <= cols
        rows, cols, src, weight = rows[keep], cols[keep], src[keep], weight[keep]
        n_dofs = 3 * self.n_mesh_vertices
        unique, entry = np.unique(rows * n_dofs + cols, return_inverse=True)
        self.pattern_rows, self.pattern_cols = unique // n_dofs, unique % n_dofs
        self._S2 = sp.csr_matrix((weight, (entry.ravel(), src)), shape=(len(unique), n_pairs * 9))
        # the exact block as a linear map of the points: face entry l of face f reads (P_γ − o)_k
        eps = np.zeros((3, 3, 3))
        eps[0, 1, 2] = eps[1, 2, 0] = eps[2, 0, 1] = 1.0
        eps[0, 2, 1] = eps[2, 1, 0] = eps[1, 0, 2] = -1.0
        k_axis = (3 - i - j) % 3
        nonzero = np.flatnonzero((al != be) & (i != j))
        gamma = (3 - al - be)[nonzero] % 3
        factor = -_sign_of_pair(al, be)[nonzero] * eps[i, j, k_axis][nonzero] / 6.0
        G = sp.csr_matrix((np.tile(factor, F),
                           ((np.arange(F)[:, None] * 81 + nonzero).ravel(),
                            (3 * self.point_triangles[:, gamma] + k_axis[nonzero]).ravel())),
                          shape=(F * 81, 3 * NP))
        self._G = G
        self._L = (self._S2 @ (self._S1 @ G)).tocsr()

    def face_hessians(self, x) -> np.ndarray:
        """The exact ∂²V/∂P² of every face (its own contribution) as (F, 9, 9) blocks, m, in the
        order (corner, axis) of its points."""
        return (self._G @ (self.points(x) - self.origin).ravel()).reshape(-1, 9, 9)

    def hessian_values(self, x, scale=1.0, project=False) -> np.ndarray:
        """Values of ``scale`` × ∂²V/∂x² (m × scale) on the entries (:attr:`pattern_rows`,
        :attr:`pattern_cols`). ``project``: every face's 9×9 block is first projected to the
        nearest positive semi-definite block (so the sum is PSD)."""
        if not project:
            return float(scale) * (self._L @ (self.points(x) - self.origin).ravel())
        H = self.face_hessians(x) * float(scale)
        lam, Q = np.linalg.eigh(H)
        H = (Q * np.maximum(lam, 0.0)[:, None, :]) @ np.swapaxes(Q, 1, 2)
        return self._S2 @ (self._S1 @ H.reshape(-1))

    def hessian_matrix(self, x, scale=1.0, project=False) -> sp.csr_matrix:
        """The symmetric sparse matrix ``scale`` × ∂²V/∂x² over all the mesh's dofs (tests, diagnostics)."""
        n = 3 * self.n_mesh_vertices
        v = self.hessian_values(x, scale, project)
        U = sp.coo_matrix((v, (self.pattern_rows, self.pattern_cols)), shape=(n, n)).tocsr()
        return (U + sp.triu(U, 1).T).tocsr()

    # ------------------------------------------------------------------ helpers
    def _centres(self, hole_centres):
        n = len(self.holes)
        if isinstance(hole_centres, str):
            if hole_centres != "rim_mean":
                raise MeshError(f"{self.name}: hole_centres must be 'rim_mean' or points in m, got {hole_centres!r}")
            return [None] * n
        a = np.asarray(hole_centres, dtype=object if isinstance(hole_centres, (list, tuple)) and any(
            isinstance(h, str) for h in hole_centres) else float)
        if a.dtype != object and a.shape == (3,):
            if not np.all(np.isfinite(a)):
                raise MeshError(f"{self.name}: hole centre must be finite, got {a.tolist()}")
            return [a.astype(float)] * n
        items = list(hole_centres)
        if len(items) != n:
            raise MeshError(f"{self.name}: {len(items)} hole centres given for {n} holes")
        out = []
        for c in items:
            if isinstance(c, str):
                if c != "rim_mean":
                    raise MeshError(f"{self.name}: a hole centre must be 'rim_mean' or a point in m, got {c!r}")
                out.append(None)
            else:
                c = np.asarray(c, float)
                if c.shape != (3,) or not np.all(np.isfinite(c)):
                    raise MeshError(f"{self.name}: a hole centre must be a finite (3,) point, got {c}")
                out.append(c)
        return out

    def __repr__(self):
        return (f"CavitySurface({self.name!r}: {len(self.triangles)} triangles on {len(self.vertices)} vertices, "
                f"{len(self.holes)} holes, rest volume {self.rest_volume * 1e9:.4g} mm^3)")


def _as_boundary_faces(mesh, faces, name, coordinates=None):
    """``faces`` (mesh vertex indices) as the mesh's boundary faces with their outward orientation;
    a :class:`MeshError` names the faces that are not on the boundary."""
    n = np.int64(mesh.n_vertices)
    if faces.min() < 0 or faces.max() >= n:
        raise MeshError(f"{name}: face vertex indices must lie in [0, {n}), got [{faces.min()}, {faces.max()}]")
    boundary = mesh.boundary_faces().astype(np.int64)

    def key(t):
        s = np.sort(t, axis=1)
        return (s[:, 0] * n + s[:, 1]) * n + s[:, 2]

    bkeys = key(boundary)
    order = np.argsort(bkeys)
    k = key(faces)
    pos = np.searchsorted(bkeys[order], k)
    pos = np.minimum(pos, len(order) - 1)
    found = bkeys[order][pos] == k
    if not np.all(found):
        bad = np.flatnonzero(~found)
        where = (coordinates if coordinates is not None else mesh.vertices[faces])[bad].mean(axis=1)
        shown = "; ".join(f"face {i} (centroid {np.round(c * 1e3, 4).tolist()} mm)" for i, c in zip(bad[:5], where[:5]))
        raise MeshError(f"{name}: {len(bad)} of {len(faces)} faces are not boundary faces of the mesh: {shown}"
                        f"{' ...' if len(bad) > 5 else ''}")
    if len(np.unique(k)) != len(k):
        raise MeshError(f"{name}: a face is given twice")
    return boundary[order][pos]


def _warn_of_reversed_winding(given, oriented, name):
    """Warn (one line naming the cavity) if triangles ``given`` wind against their ``oriented``
    versions (the same vertices, out of the solid): the user's surface pointed into the solid."""
    same = np.zeros(len(given), bool)
    for shift in range(3):  # a triangle keeps its orientation under a cyclic shift of its corners
        same |= np.all(np.roll(given, shift, axis=1) == oriented, axis=1)
    n_reversed = int(np.count_nonzero(~same))
    if n_reversed == 0:
        return
    import warnings
    what = (f"is inside-out: all its {len(given)} triangles point" if n_reversed == len(given) else
            f"has {n_reversed} of its {len(given)} triangles pointing")
    warnings.warn(f"{name}: the cavity surface {what} into the solid; repaired: taken with the mesh's orientation "
                  "(out of the solid, into the cavity)", UserWarning, stacklevel=3)


def _boundary_loops(tris, name):
    """The holes of an oriented triangle surface: its boundary edges (used by one triangle) chained
    into loops following their direction. Checks that the surface is a consistently oriented
    manifold (every edge used at most once in each direction, at most twice in all)."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    n = np.int64(tris.max() + 1)
    directed = e[:, 0] * n + e[:, 1]
    uniq, counts = np.unique(directed, return_counts=True)
    if np.any(counts > 1):
        bad = uniq[counts > 1][:5]
        raise MeshError(f"{name}: the surface is not consistently oriented (or not manifold): the directed edges "
                        f"{[(int(b // n), int(b % n)) for b in bad]} are used by more than one triangle")
    undirected = np.sort(e, axis=1)
    ukeys, ucounts = np.unique(undirected[:, 0] * n + undirected[:, 1], return_counts=True)
    if np.any(ucounts > 2):
        bad = ukeys[ucounts > 2][:5]
        raise MeshError(f"{name}: the surface is not manifold: the edges {[(int(b // n), int(b % n)) for b in bad]} "
                        "are shared by more than two triangles")
    reverse = e[:, 1] * n + e[:, 0]
    open_edges = e[~np.isin(reverse, directed)]
    if len(open_edges) == 0:
        return []
    nxt = {}
    for a, b in open_edges:
        if int(a) in nxt:
            raise MeshError(f"{name}: the holes of the surface touch at vertex {int(a)} (a rim is not a simple loop)")
        nxt[int(a)] = int(b)
    loops, seen = [], set()
    for start in nxt:
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            if v not in nxt:
                raise MeshError(f"{name}: a hole's rim is not closed at vertex {v}")
            v = nxt[v]
        if v != start:
            raise MeshError(f"{name}: the holes of the surface touch at vertex {v} (a rim is not a simple loop)")
        if len(loop) < 3:
            raise MeshError(f"{name}: a hole with {len(loop)} rim vertices")
        loops.append(np.array(loop, dtype=np.int64))
    return loops
