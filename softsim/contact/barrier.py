"""The IPC contact barrier: a term that keeps the body's boundary off static obstacles and off
itself, with continuous collision detection (CCD) in the line search.

For every pair of boundary primitives (vertex–face, edge–edge, ... of the body's surface against
obstacle triangles or against the body's own surface; a boundary vertex against a plane) closer
than the activation distance d̂, the energy is

    E = κ / d̂³ · Σ_pairs b(d², d̂²),      b(s, ŝ) = −(s − ŝ)² ln(s / ŝ)   (0 < s < ŝ, else 0),

with d the unsigned distance between the pair (IPC, Li et al. 2020; the squared-distance form of
the IPC Toolkit). b grows to infinity as d → 0, so an intersection-free start stays
intersection-free as long as no step jumps over the barrier: :meth:`Contact.max_step` caps every
line-search step at 0.8 of the first time of impact along it (vertex–plane CCD in closed form,
the IPC Toolkit's Tight-Inclusion CCD for the rest), so every accepted state has a strictly
positive distance between any two contact primitives.

Units: κ is a force (N): a vertex at d = d̂/2 from an obstacle is pushed with 4.33 κ (the
barrier's force is κ/d̂³ |∂b/∂d|). Defaults (:func:`default_activation_distance`,
:func:`default_stiffness`): d̂ = 1e-3 × the body's rest bounding-box diagonal; κ = E_max · ℓ̄ · d̂
with E_max the stiffest Young's modulus and ℓ̄ the mean boundary edge length, so that the
barrier's stiffness near d̂/2 (≈ 10 κ/d̂) is that of one boundary element (≈ E ℓ̄). Both settable.

Hessian sparsity. Against static obstacles the Hessian couples only vertices of one boundary
triangle of the body (a vertex, an edge or a face of the body against fixed obstacle geometry),
which are already coupled by the elastic pattern: that part of the pattern is static. Self-
contact couples vertices of distant faces: its pattern is *dynamic*, rebuilt between solves from
the broad-phase candidates within ``pattern_margin`` (default 4 d̂) of the positions at the start
of the solve, and kept while it covers the candidates within half that margin. A pair that comes
into contact during a solve but lies outside the pattern has each off-diagonal Hessian entry h
moved to the two diagonals as |h| (the difference is positive semi-definite, so a PSD Hessian
stays PSD and the Newton step stays a descent direction): the gradient and energy are always
exact, only that iteration's matrix is approximate (counted in ``stats["outside_pattern"]``).
"""
import time

import numpy as np

from ..constraints.base import PotentialForce
from ..errors import InvertedElementError
from ..terms.pattern import Pattern
from .obstacles import MeshObstacle, Plane

#: Fraction of the first time of impact a line-search step may take (IPC's conservative rescaling).
CCD_FRACTION = 0.8


class IntersectionError(InvertedElementError):
    """The body intersects an obstacle or itself (or touches it, distance 0), so the contact
    barrier cannot be evaluated: place the body clear of the obstacles."""


def barrier(s, s_hat):
    """b(s, ŝ) = −(s − ŝ)² ln(s/ŝ) for 0 < s < ŝ, 0 for s ≥ ŝ, +inf for s ≤ 0 (s, ŝ in m²)."""
    s = np.asarray(s, float)
    out = np.zeros_like(s)
    inside = (s > 0) & (s < s_hat)
    r = s[inside] - s_hat
    out[inside] = -r * r * np.log(s[inside] / s_hat)
    out[s <= 0] = np.inf
    return out


def barrier_derivatives(s, s_hat):
    """b'(s) and b''(s) of :func:`barrier` (0 for s ≥ ŝ), for 0 < s."""
    s = np.asarray(s, float)
    d1, d2 = np.zeros_like(s), np.zeros_like(s)
    inside = s < s_hat
    si = s[inside]
    r = si - s_hat
    log = np.log(si / s_hat)
    d1[inside] = -2.0 * r * log - r * r / si
    d2[inside] = -2.0 * log - 4.0 * r / si + r * r / (si * si)
    return d1, d2


def default_activation_distance(mesh) -> float:
    """d̂ = 1e-3 × the rest bounding-box diagonal of ``mesh``, m."""
    lo, hi = mesh.bounding_box()
    return 1e-3 * float(np.linalg.norm(hi - lo))


def default_stiffness(body, activation_distance) -> float:
    """κ = E_max · ℓ̄ · d̂, N (E_max the stiffest Young's modulus of the body, ℓ̄ the mean boundary
    edge length at rest, d̂ the activation distance)."""
    faces = body.mesh.boundary_faces()
    X = body.mesh.vertices
    lengths = np.linalg.norm(X[faces] - X[np.roll(faces, 1, axis=1)], axis=2)
    youngs = max(m.youngs_modulus for m in body.materials.values())
    return float(youngs * lengths.mean() * activation_distance)


class BoundarySurface:
    """The body's boundary as a contact surface: its vertices (global indices ``vertices``), its
    triangles and edges in local indices (0 … len(vertices) − 1), and which regions each
    boundary vertex touches (``vertex_regions``, (k, r) bool over ``region_labels``)."""

    def __init__(self, mesh):
        faces = mesh.boundary_faces()[:, :3]
        self.vertices = np.unique(faces)
        local = -np.ones(mesh.n_vertices, dtype=np.int64)
        local[self.vertices] = np.arange(len(self.vertices))
        self.local = local
        self.faces = local[faces]
        e = np.sort(self.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        self.edges = np.unique(e, axis=0)
        self.region_labels = np.unique(mesh.regions)
        tets = mesh.tets[:, :4]
        on = np.zeros((len(self.vertices), len(self.region_labels)), bool)
        lt = local[tets]
        col = np.searchsorted(self.region_labels, mesh.regions)
        for a in range(4):
            keep = lt[:, a] >= 0
            on[lt[keep, a], col[keep]] = True
        self.vertex_regions = on
        self.dofs = (3 * self.vertices[:, None] + np.arange(3)).ravel()

    def face_block_keys(self, n_dofs) -> np.ndarray:
        """Keys row·n + col (upper triangle) of the 9×9 dof blocks of every boundary triangle."""
        fd = (3 * self.vertices[self.faces][:, :, None] + np.arange(3)).reshape(-1, 9)
        R = np.repeat(fd, 9, axis=1).ravel()
        C = np.tile(fd, (1, 9)).ravel()
        up = R <= C
        return np.unique(R[up] * n_dofs + C[up])


class Contact(PotentialForce):
    """IPC barrier between the body's boundary and static obstacles, and (``self_contact``)
    between the body's own boundary faces; the line search is limited by CCD (see the module
    docstring for the energy, the guarantees and the defaults).

    Parameters
    ----------
    obstacles : sequence of :class:`~softsim.contact.Plane` / :class:`~softsim.contact.MeshObstacle`
    self_contact : bool
        Also keep the body's boundary off itself (default False). In a scene of several bodies
        (a :class:`~softsim.multibody.BodySet`) the bodies always keep off each other; with
        ``self_contact`` each body also keeps off itself.
    activation_distance : float, optional
        d̂ in m (default :func:`default_activation_distance`).
    stiffness : float, optional
        κ in N (default :func:`default_stiffness`).
    pattern_margin : float, optional
        Self-contact: the broad-phase inflation (m) of the Hessian pattern built at the start of
        a solve (default 4 d̂).
    name : str

    Examples
    --------
    A 10 mm soft cube 0.05 mm above the floor, settling under its weight:

    >>> from softsim import Material, Scene, SoftBody, box_mesh
    >>> from softsim.contact import Contact, Plane
    >>> body = SoftBody(box_mesh((0, 0, 5e-5), (0.01, 0.01, 0.01005), (2, 2, 2)), Material(1e5, 0.45, 1000.0))
    >>> scene = Scene(body, gravity=(0, 0, -9.81))
    >>> contact = scene.add(Contact([Plane()], activation_distance=1e-4))
    >>> scene.solve_static().converged
    True
    >>> weight = body.masses.sum() * 9.81
    >>> print(f"floor carries {contact.total_force(body.positions)[2] / weight:.6f} of the weight")
    floor carries 1.000000 of the weight
    >>> bool(body.positions[:, 2].min() > 0)
    True
    """

    def __init__(self, obstacles=(), self_contact=False, activation_distance=None, stiffness=None,
                 pattern_margin=None, name="contact"):
        obstacles = list(obstacles)
        for o in obstacles:
            if not isinstance(o, (Plane, MeshObstacle)):
                raise TypeError(f"contact obstacles must be softsim.contact.Plane or MeshObstacle, got {type(o).__name__}")
        names = [o.name for o in obstacles]
        if len(set(names)) != len(names):
            raise ValueError(f"contact obstacles need distinct names, got {names}")
        if "self" in names:
            raise ValueError("'self' is reserved for self-contact; rename the obstacle")
        for what, value in (("activation_distance", activation_distance), ("stiffness", stiffness),
                            ("pattern_margin", pattern_margin)):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise ValueError(f"contact {what} must be a positive number, got {value!r}")
        self.obstacles = obstacles
        self.planes = [o for o in obstacles if isinstance(o, Plane)]
        self.meshes = [o for o in obstacles if isinstance(o, MeshObstacle)]
        self.self_contact = bool(self_contact)
        self.dynamic = self.self_contact
        self.needs_projection = bool(self.meshes) or self.self_contact
        self._dhat, self._kappa, self._margin = activation_distance, stiffness, pattern_margin
        self.name = str(name)
        self.stats = {"ccd_calls": 0, "ccd_time": 0.0, "collisions": 0, "candidates": 0, "outside_pattern": 0,
                      "pattern_builds": 0}

    # ------------------------------------------------------------------ set-up
    def attach(self, body):
        super().attach(body)
        self.surface = s = BoundarySurface(body.mesh)
        self.activation_distance = float(self._dhat if self._dhat is not None else default_activation_distance(body.mesh))
        self.stiffness = float(self._kappa if self._kappa is not None else default_stiffness(body, self.activation_distance))
        self.pattern_margin = float(self._margin if self._margin is not None else 4.0 * self.activation_distance)
        self._coef = self.stiffness / self.activation_distance ** 3      # κ_IPC = κ / d̂³
        self._dofs = s.dofs
        n_dofs = body.n_dofs
        self._static_keys = s.face_block_keys(n_dofs)
        self._keys = self._static_keys
        self._pattern = None
        self._cache_x = None
        self._n_surface = len(s.vertices)
        # several bodies (a BodySet): every pair of bodies is in contact too (their pairs are found
        # like self-contact pairs, in one IPC mesh over all the bodies' surfaces)
        from ..multibody.bodyset import BodySet
        self.surface_body = (body.vertex_body()[s.vertices] if isinstance(body, BodySet) and len(body) > 1
                             else None)
        self.between_bodies = self.surface_body is not None
        if not self.obstacles and not self.self_contact and not self.between_bodies:
            raise ValueError("contact needs at least one obstacle, self_contact=True or several bodies")
        self.dynamic = self.self_contact or self.between_bodies
        self.needs_projection = bool(self.meshes) or self.dynamic
        self.ipc = None
        if self.meshes or self.dynamic:
            self._build_ipc_mesh()

    def _build_ipc_mesh(self):
        import ipctk

        # ipctk's parallel collision build and its parallel sums are not reproducible from run to
        # run (a static self-contact solve took 25-30 Newton iterations, or failed, from the same
        # input with 2 threads); with one thread contact gives the same bits every time, as every
        # other part of softsim does. Process-wide: it is ipctk's own setting.
        ipctk.set_num_threads(1)
        s = self.surface
        X = self.body.rest_positions
        verts, faces, owner = [X[s.vertices]], [s.faces], [np.full(self._n_surface, -1)]
        offset = self._n_surface
        for k, o in enumerate(self.meshes):
            verts.append(o.vertices)
            faces.append(o.faces + offset)
            owner.append(np.full(len(o.vertices), k))
            offset += len(o.vertices)
        self._obstacle_vertices = np.vstack(verts[1:]) if len(verts) > 1 else np.zeros((0, 3))
        counts = np.cumsum([0] + [len(o.vertices) for o in self.meshes])
        self._obstacle_rows = {o.name: slice(int(a), int(b)) for o, a, b in zip(self.meshes, counts[:-1], counts[1:])}
        self._obstacle_rest = {o.name: o.vertices.copy() for o in self.meshes}
        self._obstacle_reference = None   # obstacle vertices before the last move (friction's slip)
        self.vertex_owner = np.concatenate(owner)      # −1: the body, k: self.meshes[k]
        F = np.ascontiguousarray(np.vstack(faces), dtype=np.int32)
        E = np.ascontiguousarray(ipctk.edges(F), dtype=np.int32)
        mesh = ipctk.CollisionMesh(np.vstack(verts), E, F)
        allowed = ipctk.make_static_obstacle_filter(self._n_surface)
        if not self.self_contact:   # no pair within one body: each body (and the obstacles) one patch
            own = self.surface_body if self.between_bodies else np.zeros(self._n_surface, np.int64)
            patches = np.concatenate([own, np.full(len(self.vertex_owner) - self._n_surface, -1)])
            allowed = allowed & ipctk.make_vertex_patches_filter(patches.astype(np.int32))
        mesh.can_collide = allowed
        self.ipc = mesh
        self._ipc_edges, self._ipc_faces = E, F
        self._potential = ipctk.BarrierPotential(self.activation_distance, self._coef)
        self._ipctk = ipctk   # broad phase: LBVH (4x faster than the default hash grid on the inchworm lattice)

    # ------------------------------------------------------------------ geometry at x
    def _ipc_vertices(self, x):
        return np.ascontiguousarray(np.vstack([x[self.surface.vertices], self._obstacle_vertices]))

    def _ipc_reference_vertices(self, x):
        """As :meth:`_ipc_vertices`, with the mesh obstacles where they were before their last
        :meth:`move_obstacle` since the last commit (the start of the step: friction's slip
        reference, so that a moving obstacle drags what it touches)."""
        ob = self._obstacle_vertices if self._obstacle_reference is None else self._obstacle_reference
        return np.ascontiguousarray(np.vstack([x[self.surface.vertices], ob]))

    # ------------------------------------------------------------------ kinematic obstacles
    def move_obstacle(self, name, vertices=None, translation=None, rotation=None, x=None):
        """Move the mesh obstacle ``name`` (a kinematic obstacle: a pusher, a moving jaw) for the
        next solve or step: to ``vertices`` (k, 3) m, or rigidly from where it was given, its
        vertices turned by ``rotation`` (3, 3) about their centroid and moved by ``translation``
        (3,) m. The sweep from the old to the new place is checked by CCD against the bodies at
        ``x`` (default their current positions): a move that would pass through a body raises
        :class:`IntersectionError` (take smaller steps). Friction measures the slip of the step
        from the obstacle's place before the move (until the next commit).
        """
        if self.ipc is None or name not in self._obstacle_rows:
            raise ValueError(f"{self.name}: no mesh obstacle {name!r} to move "
                             f"(mesh obstacles: {sorted(getattr(self, '_obstacle_rows', {}))})")
        rest = self._obstacle_rest[name]
        if vertices is None:
            new = rest.copy()
            if rotation is not None:
                R = np.asarray(rotation, float).reshape(3, 3)
                c = rest.mean(axis=0)
                new = c + (rest - c) @ R.T
            if translation is not None:
                new = new + np.asarray(translation, float).reshape(3)
        else:
            new = np.asarray(vertices, float).reshape(rest.shape)
        if not np.all(np.isfinite(new)):
            raise ValueError(f"{self.name}: obstacle {name!r} moved to non-finite positions")
        x = self.body.positions if x is None else np.asarray(x, float)
        moved = self._obstacle_vertices.copy()
        moved[self._obstacle_rows[name]] = new
        V0 = self._ipc_vertices(x)
        V1 = np.ascontiguousarray(np.vstack([x[self.surface.vertices], moved]))
        alpha = float(self._ipctk.compute_collision_free_stepsize(self.ipc, V0, V1, 0.0, self._ipctk.LBVH()))
        if alpha < 1.0 or self._ipctk.has_intersections(self.ipc, V1):
            raise IntersectionError(f"{self.name}: moving obstacle {name!r} would pass through a body (at "
                                    f"{alpha:.3g} of the move); move it in smaller steps")
        if self._obstacle_reference is None:
            self._obstacle_reference = self._obstacle_vertices
        self._obstacle_vertices = moved
        next(o for o in self.meshes if o.name == name).vertices = new.copy()
        self._cache_x = None

    def commit(self):
        self._obstacle_reference = None

    def _state(self, x):
        """Plane distances and IPC collisions at x (cached until x changes)."""
        if self._cache_x is not None and np.array_equal(self._cache_x, x):
            return self._cache
        xs = x[self.surface.vertices]
        dhat = self.activation_distance
        planes = []
        for p in self.planes:
            d = p.signed_distances(xs)
            close = np.flatnonzero(d < dhat)
            planes.append((close, d[close], d.min() if len(d) else np.inf))
        ipc = None
        if self.ipc is not None:
            V = self._ipc_vertices(x)
            collisions = self._ipctk.NormalCollisions()
            collisions.build(self.ipc, V, dhat, 0.0, self._ipctk.LBVH())
            ipc = (V, collisions)
            self.stats["collisions"] = len(collisions) + sum(len(c) for c, _, _ in planes)
        else:
            self.stats["collisions"] = sum(len(c) for c, _, _ in planes)
        self._cache_x, self._cache = x.copy(), (planes, ipc)
        return self._cache

    def solution_changed(self, x):
        pass   # the state is recomputed lazily when x differs from the cached one

    # ------------------------------------------------------------------ values
    def energy(self, x):
        planes, ipc = self._state(x)
        e = 0.0
        s_hat = self.activation_distance ** 2
        for close, d, dmin in planes:
            if dmin <= 0:
                return np.inf
            e += self._coef * float(np.sum(barrier(d * d, s_hat)))
        if ipc is not None and len(ipc[1]):
            V, collisions = ipc
            if collisions.compute_minimum_distance(self.ipc, V) <= 0:
                return np.inf
            e += float(self._potential(collisions, self.ipc, V))
        return e

    def _surface_gradient(self, x):
        """∂E/∂x of the surface vertices, (k, 3) N."""
        planes, ipc = self._state(x)
        g = np.zeros((self._n_surface, 3))
        s_hat = self.activation_distance ** 2
        for p, (close, d, _) in zip(self.planes, planes):
            d1, _ = barrier_derivatives(d * d, s_hat)
            g[close] += (self._coef * 2.0 * d * d1)[:, None] * p.normal
        if ipc is not None and len(ipc[1]):
            V, collisions = ipc
            g += self._potential.gradient(collisions, self.ipc, V).reshape(-1, 3)[:self._n_surface]
        return g

    def gradient(self, x):
        return self._dofs, self._surface_gradient(x).ravel()

    def contact_forces(self, x) -> np.ndarray:
        """Forces of the barrier on every vertex of the body at x, (n, 3) N (−∂E/∂x)."""
        f = np.zeros((self.body.n_vertices, 3))
        f[self.surface.vertices] = -self._surface_gradient(x)
        return f

    def output_geometry(self, x) -> list:
        """The obstacles in the output files: each one's :meth:`~softsim.contact.obstacles.Obstacle.surface`
        beside the body at ``x`` (a plane as a finite square under the body, part ``floor``; a
        mesh obstacle as its triangles, part ``obstacles``)."""
        from ..io.parts import OutputPiece

        return [OutputPiece(o.output_part, o.name, *o.surface(x)) for o in self.obstacles]

    def output_body_fields(self, x) -> dict:
        """``contact_pressure_Pa`` (point data): the magnitude of the barrier's force on each
        boundary vertex at ``x`` over the vertex's share of the boundary area seen along that force
        (a third of every boundary triangle it is a corner of, projected on the plane normal to the
        force: a floor's pressure counts the bottom faces, not the side walls); 0 away from contact
        and inside."""
        s = self.surface
        tri = x[s.vertices][s.faces]
        area_vectors = 0.5 * np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])      # (f, 3) m²
        force = -self._surface_gradient(x)                                               # (k, 3) N
        magnitude = np.linalg.norm(force, axis=1)
        direction = force / np.where(magnitude > 0, magnitude, 1.0)[:, None]
        seen = np.abs(np.einsum("fcj,fj->fc", direction[s.faces], area_vectors)) / 3.0      # (f, 3) m²
        share = np.zeros(len(s.vertices))
        np.add.at(share, s.faces.ravel(), seen.ravel())
        pressure = np.zeros(self.body.n_vertices)
        pressure[s.vertices] = np.where(share > 0, magnitude / np.where(share > 0, share, 1.0), 0.0)
        return {"contact_pressure_Pa": ("point", pressure)}

    def total_force(self, x) -> np.ndarray:
        """Resultant force (3,) N the obstacles (and the body itself: zero sum) exert on the body."""
        return self.contact_forces(x).sum(axis=0)

    def plane_normal_forces(self, x):
        """Per plane: (local surface vertex indices, normal force magnitudes λ ≥ 0 in N) of the
        vertices within d̂ of it at x (what friction lags)."""
        planes, _ = self._state(x)
        s_hat = self.activation_distance ** 2
        out = []
        for close, d, _ in planes:
            d1, _ = barrier_derivatives(d * d, s_hat)
            out.append((close, -self._coef * 2.0 * d * d1))
        return out

    def minimum_distance(self, x) -> float:
        """The smallest distance between any two contact primitives within d̂ at x (inf if none), m."""
        planes, ipc = self._state(x)
        dmin = min([float(d.min()) for _, d, _ in planes if len(d)], default=np.inf)
        if ipc is not None and len(ipc[1]):
            dmin = min(dmin, float(np.sqrt(max(ipc[1].compute_minimum_distance(self.ipc, ipc[0]), 0.0))))
        return dmin

    # ------------------------------------------------------------------ Hessian
    def pattern(self):
        if self._pattern is None or (self.dynamic and not self._covers(self.body.positions)):
            keys = self._static_keys
            if self.dynamic:
                keys = np.union1d(keys, self._self_keys(self.body.positions, self.pattern_margin))
                self.stats["pattern_builds"] += 1
            n = self.body.n_dofs
            self._keys = keys
            self._pattern = Pattern(keys // n, keys % n)
        return self._pattern

    def _self_keys(self, x, radius):
        """Pattern keys of the body–body broad-phase candidates within ``radius`` at x."""
        ipctk = self._ipctk
        candidates = ipctk.Candidates()
        candidates.build(self.ipc, self._ipc_vertices(x), radius, self._ipctk.LBVH())
        self.stats["candidates"] = len(candidates.ee_candidates) + len(candidates.fv_candidates)
        E, F = self._ipc_edges, self._ipc_faces
        stencils = []
        if len(candidates.ee_candidates):
            ids = np.array([(c.edge0_id, c.edge1_id) for c in candidates.ee_candidates])
            stencils.append(np.hstack([E[ids[:, 0]], E[ids[:, 1]]]))
        if len(candidates.fv_candidates):
            ids = np.array([(c.face_id, c.vertex_id) for c in candidates.fv_candidates])
            stencils.append(np.hstack([F[ids[:, 0]], ids[:, 1:]]))
        if not stencils:
            return np.zeros(0, dtype=np.int64)
        st = np.vstack(stencils)
        st = st[np.all(st < self._n_surface, axis=1)]          # body–body stencils only
        gv = self.surface.vertices[st]                            # (k, 4) global vertices
        dofs = (3 * gv[:, :, None] + np.arange(3)).reshape(-1, 12)
        R = np.repeat(dofs, 12, axis=1).ravel()
        C = np.tile(dofs, (1, 12)).ravel()
        up = R <= C
        return np.unique(R[up] * self.body.n_dofs + C[up])

    def _covers(self, x) -> bool:
        needed = self._self_keys(x, 0.5 * self.pattern_margin)
        return bool(np.all(np.isin(needed, self._keys, assume_unique=True)))

    def hessian(self, x, project=False):
        planes, ipc = self._state(x)
        n = self.body.n_dofs
        rows, cols, vals = [], [], []
        s_hat = self.activation_distance ** 2
        for p, (close, d, _) in zip(self.planes, planes):
            d1, d2 = barrier_derivatives(d * d, s_hat)
            coef = self._coef * (2.0 * d1 + 4.0 * d * d * d2)
            if project:
                coef = np.maximum(coef, 0.0)
            block = coef[:, None, None] * np.outer(p.normal, p.normal)[None]       # (k, 3, 3)
            dofs = 3 * self.surface.vertices[close][:, None] + np.arange(3)        # (k, 3)
            rows.append(np.repeat(dofs, 3, axis=1).ravel())
            cols.append(np.tile(dofs, (1, 3)).ravel())
            vals.append(block.ravel())
        if ipc is not None and len(ipc[1]):
            V, collisions = ipc
            method = self._ipctk.PSDProjectionMethod.CLAMP if project else self._ipctk.PSDProjectionMethod.NONE
            H = self._potential.hessian(collisions, self.ipc, V, method).tocoo()
            k = 3 * self._n_surface
            keep = (H.row < k) & (H.col < k)
            rows.append(self._dofs[H.row[keep]])
            cols.append(self._dofs[H.col[keep]])
            vals.append(H.data[keep])
        return self.pattern_values(rows, cols, vals)

    def pattern_values(self, rows, cols, vals):
        """One value per entry of :meth:`pattern` from lists of (row dofs, col dofs, values) of a
        symmetric matrix (both triangles or the upper one; the lower entries are dropped);
        entries outside the pattern go onto the diagonals as |h| (see the module docstring)."""
        n = self.body.n_dofs
        values = np.zeros(len(self._keys))
        if not rows:
            return values
        r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        up = r <= c
        r, c, v = r[up], c[up], v[up]
        keys = r * n + c
        slots = np.searchsorted(self._keys, keys)
        slots = np.minimum(slots, len(self._keys) - 1)
        inside = self._keys[slots] == keys
        if not np.all(inside):   # pairs outside the pattern: |h| onto both diagonals (stays PSD)
            out = ~inside
            self.stats["outside_pattern"] += int(out.sum())
            a = np.abs(v[out])
            for d in (r[out], c[out]):
                dslots = np.searchsorted(self._keys, d * n + d)
                values += np.bincount(dslots, a, minlength=len(self._keys))
        values += np.bincount(slots[inside], v[inside], minlength=len(self._keys))
        return values

    # ------------------------------------------------------------------ line search
    def max_step(self, x, dx):
        t0 = time.perf_counter()
        alpha = 1.0
        xs, dxs = x[self.surface.vertices], dx[self.surface.vertices]
        for p in self.planes:
            d = p.signed_distances(xs)
            approach = -(dxs @ p.normal)
            hit = approach > 0
            if np.any(hit):
                toi = d[hit] / approach[hit]
                if toi.min() < 1.0 / CCD_FRACTION:
                    alpha = min(alpha, CCD_FRACTION * float(toi.min()))
        if self.ipc is not None:
            V0 = self._ipc_vertices(x)
            V1 = self._ipc_vertices(x + dx)
            alpha = min(alpha, float(self._ipctk.compute_collision_free_stepsize(self.ipc, V0, V1, 0.0,
                                                                                  self._ipctk.LBVH())))
        self.stats["ccd_calls"] += 1
        self.stats["ccd_time"] += time.perf_counter() - t0
        return alpha

    def settle_static_solve(self, scene, solve, where=""):
        """A static solve of ``scene`` (``solve()``: Newton with load stepping, no commit) that
        reports a start on or behind an obstacle at once and settles a free body that starts out
        of contact (:func:`softsim.contact.settle.settled_solve`; called by the static solver for
        the scene's first contact term, which handles them all)."""
        from .settle import settled_solve
        return settled_solve(scene, solve, where)

    def begin_solve(self, x):
        self.check_valid(x)   # a start on or behind an obstacle: say so (the energy would be inf)

    def is_valid(self, x):
        return bool(np.isfinite(self.energy(x)))

    def check_valid(self, x, where=""):
        xs = x[self.surface.vertices]
        for p in self.planes:
            d = p.signed_distances(xs)
            if np.any(d <= 0):
                bad = int(np.sum(d <= 0))
                raise IntersectionError(f"{where}{self.name}: {bad} boundary vertices are on or behind the plane "
                                        f"{p.name!r} (smallest distance {d.min():.3e} m); place the body on its free "
                                        f"side")
        if self.ipc is not None:
            V = self._ipc_vertices(x)
            if self._ipctk.has_intersections(self.ipc, V):
                what = ("itself or an obstacle" if self.self_contact else
                    "another body or an obstacle" if self.between_bodies else "an obstacle")
                raise IntersectionError(f"{where}{self.name}: the body's boundary intersects {what}; place it clear")
        if not np.isfinite(self.energy(x)):
            raise IntersectionError(f"{where}{self.name}: the body touches an obstacle (distance 0)")

    def explain_invalid(self, rejected, trials):
        return f"; {rejected} of {trials} trial steps touched an obstacle ({self.name})"
