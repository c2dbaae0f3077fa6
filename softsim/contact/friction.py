"""Smoothed Coulomb friction with lagged normal forces and tangent bases (IPC), per pair of
contact regions (a body region × an obstacle, or the body with itself) with its own μ.

For every contact pair k of the :class:`~softsim.contact.barrier.Contact` term within d̂ at the
start of a solve x⁰ (the committed state of a quasi-static solve, xₙ of an implicit-Euler step),
the normal force magnitude λ_k and the tangent basis T_k are frozen there ("lagged"), and the
dissipative potential

    D(x) = Σ_k μ_k λ_k f₀(‖u_k‖),      u_k = T_kᵀ (x − x⁰) (the pair's relative tangential
                                         displacement over the step),

    f₀(y) = −y³/(3ε²) + y²/ε + ε/3  (y < ε),   f₀(y) = y  (y ≥ ε)

is added to the objective: its force μ λ f₀'(y) û is Coulomb's μλ opposing the slip once the slip
exceeds ε (``slip_displacement``) and grows smoothly from zero below it (static friction as a
stiff, smoothed spring). Quasi-statically the slip is the solve's displacement; in implicit Euler
it is h v, so ε = ε_v h for a velocity threshold ε_v (IPC suggests ε_v ≈ 1e-3 m/s). A contact
that should stick (tangential load F_t < μλ) settles at the slip y = ε(1 − √(1 − F_t/μλ)) ≤ ε:
ε is the creep budget, choose it from the step's expected displacement. One lag per solve:
λ and T are those of the solve's start; :meth:`Friction.hold_reference` keeps the slip's
reference at a step's start over several solves, so that a step can be re-solved with λ and T
lagged at its last solution (IPC's lagged iterations, :meth:`Friction.lag_change` says when
they have settled).

Where every contact of a body slides, nothing resists its rigid slide along the surface but the
friction, which has no stiffness along the slip: the Hessian is singular there and the Newton
step unbounded. :meth:`Friction.max_step` caps the line search's first trial at a tangential
move of ``max_slip_step`` (the body's size), and backtracking finds where a contact sticks.

μ per pair: ``pairs={(region, obstacle): μ}`` with a body region label (int) or region name and
an obstacle name or ``"self"``; ``"*"`` matches any; other pairs use ``mu``. A boundary vertex
shared by several regions takes the largest μ among them. :meth:`Friction.set_mu` changes a
pair between solves (switchable feet).
"""
import numpy as np

from ..constraints.base import PotentialForce
from .barrier import Contact


def f0(y, eps):
    """The smoothed friction potential's profile f₀ (m), for slips y ≥ 0 (m)."""
    y = np.asarray(y, float)
    return np.where(y < eps, -y ** 3 / (3 * eps ** 2) + y ** 2 / eps + eps / 3, y)


def f1_over_y(y, eps):
    """f₀'(y)/y (1/m), finite at y = 0 (2/ε)."""
    y = np.asarray(y, float)
    return np.where(y < eps, 2.0 / eps - y / eps ** 2, 1.0 / np.maximum(y, eps))


def _hessian_uu(y, eps):
    """(f₀'' − f₀'/y)/y² (1/m³), the coefficient of u uᵀ in f₀'s Hessian (0 at y = 0)."""
    y = np.asarray(y, float)
    out = -1.0 / np.maximum(y, eps) ** 3
    small = (y < eps) & (y > 0)
    out[small] = -1.0 / (eps ** 2 * y[small])
    out[y <= 0] = 0.0
    return out


class Friction(PotentialForce):
    """Smoothed, lagged Coulomb friction on the pairs of a :class:`~softsim.contact.Contact`
    term (see the module docstring).

    Parameters
    ----------
    contact : Contact
        The barrier term whose pairs carry friction (added to the scene before this term).
    mu : float
        Friction coefficient of every pair not in ``pairs`` (default 0.5).
    pairs : dict, optional
        ``{(region, obstacle): μ}``: region label or name (or ``"*"``), obstacle name or
        ``"self"`` (or ``"*"``).
    slip_displacement : float, optional
        ε in m, the slip below which friction is a smoothed stiff spring (default 0.1 d̂ of the
        contact; for implicit Euler use ε_v · h).
    max_slip_step : float, optional
        Trust region of the line search, m: no Newton step moves a vertex that carries friction
        tangentially further than this (default: the body's rest bounding-box diagonal). A
        contact that slides (slip > ε) has no stiffness along its slip, so when every contact of
        a free body slides (a foot whose lagged normal forces are small, a re-lagged step), the
        rigid translation along the floor is a zero mode of the Hessian and the Newton step
        along it is unbounded (10⁸ m measured on the inchworm): not a prediction, only a
        direction. The cap lets the backtracking line search find the point where a contact
        sticks again (its smoothed stiffness 2μλ/ε then fixes the mode).
    name : str

    Examples
    --------
    >>> from softsim import Material, Scene, SoftBody, box_mesh
    >>> from softsim.contact import Contact, Friction, Plane
    >>> body = SoftBody(box_mesh((0, 0, 5e-5), (0.01, 0.01, 0.01005), (2, 2, 2)), Material(1e5, 0.45, 1000.0))
    >>> scene = Scene(body, gravity=(0, 0, -9.81))
    >>> contact = scene.add(Contact([Plane(name="floor")], activation_distance=1e-4))
    >>> friction = scene.add(Friction(contact, mu=0.8))
    >>> friction.mu_of(0, "floor")
    0.8
    """

    def __init__(self, contact, mu=0.5, pairs=None, slip_displacement=None, max_slip_step=None, name="friction"):
        if not isinstance(contact, Contact):
            raise TypeError(f"friction needs the softsim.contact.Contact term it acts on, got {type(contact).__name__}")
        self.contact = contact
        self.mu = _coefficient(mu, "mu")
        self.pairs = {}
        for key, value in dict(pairs or {}).items():
            self.pairs[self._key(*key)] = _coefficient(value, f"mu of {key}")
        if slip_displacement is not None and not (np.isfinite(slip_displacement) and slip_displacement > 0):
            raise ValueError(f"friction slip_displacement must be a positive length (m), got {slip_displacement!r}")
        self._eps = slip_displacement
        if max_slip_step is not None and not (np.isfinite(max_slip_step) and max_slip_step > 0):
            raise ValueError(f"friction max_slip_step must be a positive length (m), got {max_slip_step!r}")
        self._max_slip = max_slip_step
        self.name = str(name)
        self._lag = None
        self.slip_reference = None
        #: When set (N), every pair within d̂ is lagged with this bound instead of μλ: friction
        #: then holds the tangential motion (a stiff smoothed spring), as a settling static
        #: solve's first stage does (:mod:`softsim.contact.settle`).
        self.holding_bound = None

    @staticmethod
    def _key(region, obstacle):
        return (region if isinstance(region, str) else int(region), str(obstacle))

    # ------------------------------------------------------------------ set-up, μ table
    def attach(self, body):
        super().attach(body)
        if self.contact.body is not body:
            raise ValueError("friction: add its Contact term to the same scene first")
        c = self.contact
        self.slip_displacement = float(self._eps if self._eps is not None else 0.1 * c.activation_distance)
        lo, hi = body.mesh.bounding_box()
        self.max_slip_step = float(self._max_slip if self._max_slip is not None else np.linalg.norm(hi - lo))
        self.dynamic = c.dynamic
        self.needs_projection = c.needs_projection
        names = body.mesh.region_names
        known = {str(names.get(int(r), r)) for r in c.surface.region_labels} | {int(r) for r in c.surface.region_labels}
        obstacles = {o.name for o in c.obstacles} | {"self"}
        for region, obstacle in self.pairs:
            if region != "*" and region not in known:
                raise ValueError(f"friction pair ({region!r}, {obstacle!r}): no region {region!r} on the body "
                                 f"(regions: {sorted(map(str, known))})")
            if obstacle != "*" and obstacle not in obstacles:
                raise ValueError(f"friction pair ({region!r}, {obstacle!r}): no obstacle {obstacle!r} "
                                 f"(obstacles: {sorted(obstacles)})")

    def mu_of(self, region, obstacle) -> float:
        """μ of a body region (label or name) against an obstacle name (or ``"self"``)."""
        label = region if isinstance(region, str) else int(region)
        name = self.body.mesh.region_names.get(label) if not isinstance(label, str) else label
        for key in ((label, obstacle), (name, obstacle), (label, "*"), (name, "*"), ("*", obstacle)):
            if key in self.pairs:
                return self.pairs[key]
        return self.mu

    def set_mu(self, region, obstacle, mu):
        """Set μ of a pair (takes effect at the next solve's lag)."""
        self.pairs[self._key(region, obstacle)] = _coefficient(mu, f"mu of ({region!r}, {obstacle!r})")

    def vertex_mu(self, obstacle) -> np.ndarray:
        """μ of every boundary vertex of the contact surface against ``obstacle`` (largest over the
        regions the vertex touches)."""
        s = self.contact.surface
        per_region = np.array([self.mu_of(int(r), obstacle) for r in s.region_labels])
        return np.where(s.vertex_regions, per_region[None, :], -np.inf).max(axis=1)

    # ------------------------------------------------------------------ the lag
    def begin_solve(self, x):
        self.lag(x, self.slip_reference)

    def hold_reference(self, reference):
        """Measure the slip of every following solve from ``reference`` (n, 3) m instead of the
        solve's start, until :meth:`release_reference`: the normal forces and tangent bases are
        still lagged at each solve's start (every load increment's too). A quasi-static step
        (a gait phase) holds its start, so that its load increments and its further *lagged
        iterations* (IPC updates λ and T at the last solution and solves again until they stop
        changing) all measure the slip over the whole step."""
        self.slip_reference = np.array(reference, float)

    def release_reference(self):
        """Measure the slip from each solve's start again (the default)."""
        self.slip_reference = None

    def lag(self, x, reference=None):
        """Freeze the normal forces and tangent bases at x and the slip's reference positions at
        ``reference`` (default x); called at the start of every solve."""
        c = self.contact
        x0 = np.array(x if reference is None else reference, float)
        x = np.asarray(x, float)
        planes = []
        for p, (close, lam) in zip(c.planes, c.plane_normal_forces(x)):
            weight = self.vertex_mu(p.name)[close] * lam
            if self.holding_bound is not None:
                weight = np.where(lam > 0, float(self.holding_bound), 0.0)
            keep = weight > 0
            planes.append((close[keep], weight[keep]))
        tangential = None
        if c.ipc is not None:
            import ipctk

            tangential = (c._ipc_reference_vertices(x0), self._tangential_collisions(x),
                          ipctk.FrictionPotential(self.slip_displacement))
        self._lag = (x0, planes, tangential)

    def _tangential_collisions(self, x):
        """ipctk's tangential collisions (normal forces, tangent bases, per-pair μ) of the mesh and
        self-contact pairs at x."""
        import ipctk

        c = self.contact
        _, (V, collisions) = c._state(x)
        tc = ipctk.TangentialCollisions()
        if len(collisions):
            tc.build(c.ipc, V, collisions, c._potential, 1.0)
            self._set_collision_mu(tc)
            if self.holding_bound is not None:
                for group in (tc.vv_collisions, tc.ev_collisions, tc.ee_collisions, tc.fv_collisions):
                    for col in group:
                        mu = float(self.holding_bound) / max(float(col.normal_force_magnitude), 1e-300)
                        col.mu_s = col.mu_k = col.mu_s_effective_lagged = col.mu_k_effective_lagged = mu
        return tc

    def bound_total(self, x) -> float:
        """Σ μλ (N) over every contact pair at x: the most tangential force friction can carry."""
        total = float(self._plane_weights(x).sum())
        if self.contact.ipc is not None:
            holding, self.holding_bound = self.holding_bound, None
            try:
                total += sum(col.mu_k * col.normal_force_magnitude for col in self._tangential_collisions(x))
            finally:
                self.holding_bound = holding
        return total

    def _plane_weights(self, x):
        """μλ (N) of every contact-surface vertex against every plane at x, (planes, k)."""
        c = self.contact
        out = np.zeros((len(c.planes), len(c.surface.vertices)))
        for i, (p, (close, lam)) in enumerate(zip(c.planes, c.plane_normal_forces(x))):
            out[i, close] = self.vertex_mu(p.name)[close] * lam
        return out

    def lag_change(self, x) -> float:
        """How much the lagged friction bounds μλ would change if they were lagged at x instead:
        Σ|μλ(x) − μλ_lagged| / Σ μλ(x) over the plane contacts, and the relative change of
        Σ μλ over the mesh and self-contact pairs (0 before any lag). A lagged iteration
        (:meth:`hold_reference`) is worth it while this is not small."""
        if self._lag is None:
            return 0.0
        c = self.contact
        change = 0.0
        if c.planes:
            now = self._plane_weights(x)
            lagged = np.zeros_like(now)
            for i, (close, weight) in enumerate(self._lag[1]):
                lagged[i, close] = weight
            change = float(np.abs(now - lagged).sum() / max(now.sum(), 1e-300))
        if self._lag[2] is not None:
            tc = self._tangential_collisions(x)
            total = lambda t: sum(col.mu_k * col.normal_force_magnitude for col in t)   # noqa: E731
            now, lagged = total(tc), total(self._lag[2][1])
            if now > 0 or lagged > 0:
                change = max(change, abs(now - lagged) / max(now, lagged))
        return change

    def _set_collision_mu(self, tc):
        c = self.contact
        s = c.surface
        n_s = len(s.vertices)
        names = [o.name for o in c.meshes]
        tables = {}
        for group in (tc.vv_collisions, tc.ev_collisions, tc.ee_collisions, tc.fv_collisions):
            for col in group:
                ids = [i for i in col.vertex_ids(c._ipc_edges, c._ipc_faces) if i >= 0]
                body = [i for i in ids if i < n_s]
                others = [c.vertex_owner[i] for i in ids if i >= n_s]
                obstacle = names[others[0]] if others else "self"
                if obstacle not in tables:
                    tables[obstacle] = self.vertex_mu(obstacle)
                mu = float(max(tables[obstacle][body])) if body else self.mu
                col.mu_s = col.mu_k = mu
                # ipctk ≥ 1.6 applies the *effective lagged* μ, set from the μ given to build (1.0):
                # setting only mu_s / mu_k left every mesh and self-contact pair at μ = 1
                col.mu_s_effective_lagged = col.mu_k_effective_lagged = mu

    # ------------------------------------------------------------------ values
    def _plane_terms(self, x):
        x0, planes, _ = self._lag
        verts = self.contact.surface.vertices
        for p, (close, weight) in zip(self.contact.planes, planes):
            u = (x[verts[close]] - x0[verts[close]]) @ p.tangents        # (k, 2)
            yield p, close, weight, u, np.linalg.norm(u, axis=1)

    def _ipc_displacements(self, x):
        V0, tc, potential = self._lag[2]
        return np.ascontiguousarray(self.contact._ipc_vertices(x) - V0), tc, potential

    def energy(self, x):
        if self._lag is None:
            return 0.0
        eps = self.slip_displacement
        e = sum(float(np.sum(w * f0(y, eps))) for _, _, w, _, y in self._plane_terms(x))
        if self._lag[2] is not None and not self._lag[2][1].empty():
            U, tc, potential = self._ipc_displacements(x)
            e += float(potential(tc, self.contact.ipc, U))
        return e

    def gradient(self, x):
        c = self.contact
        g = np.zeros((len(c.surface.vertices), 3))
        if self._lag is not None:
            eps = self.slip_displacement
            for p, close, w, u, y in self._plane_terms(x):
                g[close] += ((w * f1_over_y(y, eps))[:, None] * u) @ p.tangents.T
            if self._lag[2] is not None and not self._lag[2][1].empty():
                U, tc, potential = self._ipc_displacements(x)
                g += potential.gradient(tc, c.ipc, U).reshape(-1, 3)[:len(g)]
        return c.surface.dofs, g.ravel()

    def pattern(self):
        return self.contact.pattern()

    def hessian(self, x, project=False):
        c = self.contact
        rows, cols, vals = [], [], []
        if self._lag is not None:
            eps = self.slip_displacement
            for p, close, w, u, y in self._plane_terms(x):
                T = p.tangents
                A = (f1_over_y(y, eps)[:, None, None] * np.eye(2)[None] +
                     _hessian_uu(y, eps)[:, None, None] * u[:, :, None] * u[:, None, :])
                block = w[:, None, None] * np.einsum("ia,kab,jb->kij", T, A, T)
                dofs = 3 * c.surface.vertices[close][:, None] + np.arange(3)
                rows.append(np.repeat(dofs, 3, axis=1).ravel())
                cols.append(np.tile(dofs, (1, 3)).ravel())
                vals.append(block.ravel())
            if self._lag[2] is not None and not self._lag[2][1].empty():
                import ipctk

                U, tc, potential = self._ipc_displacements(x)
                method = ipctk.PSDProjectionMethod.CLAMP if project else ipctk.PSDProjectionMethod.NONE
                H = potential.hessian(tc, c.ipc, U, method).tocoo()
                k = 3 * len(c.surface.vertices)
                keep = (H.row < k) & (H.col < k)
                rows.append(c.surface.dofs[H.row[keep]])
                cols.append(c.surface.dofs[H.col[keep]])
                vals.append(H.data[keep])
        return c.pattern_values(rows, cols, vals)

    # ------------------------------------------------------------------ line search
    def max_step(self, x, dx):
        """The fraction of ``dx`` at which the line search starts: no further than the first
        point where a sliding plane contact's slip passes through zero, and no friction-carrying
        vertex moved tangentially further than ``max_slip_step`` (1 for an ordinary step; see
        the class docstring)."""
        if self._lag is None:
            return 1.0
        c = self.contact
        verts = c.surface.vertices
        eps = self.slip_displacement
        alpha, largest = 1.0, 0.0
        for p, close, _, u, y in self._plane_terms(x):
            if not len(close):
                continue
            du = dx[verts[close]] @ p.tangents                    # (k, 2) tangential step
            n2 = (du * du).sum(axis=1)
            largest = max(largest, float(np.sqrt(n2.max())))
            # Coulomb's kink: a sliding contact (y ≥ ε) whose slip the step turns back through
            # |u| < ε at α* = −u·du/|du|²; the Newton model (no curvature along the slip) misses it
            with np.errstate(divide="ignore", invalid="ignore"):
                at = -(u * du).sum(axis=1) / n2
            turn = (y >= eps) & (n2 > 0) & (at > 0) & (at < alpha)
            if np.any(turn):
                closest = np.linalg.norm(u[turn] + at[turn, None] * du[turn], axis=1)
                crossing = at[turn][closest < eps]
                if len(crossing):
                    alpha = min(alpha, float(crossing.min()))
        if self._lag[2] is not None and not self._lag[2][1].empty():
            largest = max(largest, float(np.linalg.norm(dx[verts], axis=1).max()))
        if alpha * largest > self.max_slip_step:
            alpha = self.max_slip_step / largest
        return alpha

    def friction_forces(self, x) -> np.ndarray:
        """Friction forces on every vertex at x, (n, 3) N (−∂D/∂x)."""
        f = np.zeros((self.body.n_vertices, 3))
        dofs, g = self.gradient(x)
        f.ravel()[dofs] -= g
        return f


def _coefficient(value, what):
    v = float(value)
    if not (np.isfinite(v) and v >= 0):
        raise ValueError(f"friction {what} must be a finite number >= 0, got {value!r}")
    return v
