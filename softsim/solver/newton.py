"""Newton's method on the total potential energy, with exact Lagrange-multiplier constraints.

Unknowns are the free vertex positions x (Dirichlet vertices are held at their targets) and
the multipliers T of the active constraints; x is iterated as displacements u = x − X from the
rest positions X, which keeps their full precision (see :attr:`SoftBody.displacements`). Each iteration solves the KKT system

    [ K   Jᵀ ] [dx]     [ g + Jᵀ T ]        K = ∇²E + Σ T_i ∇²c_i
    [ J   0  ] [dT] = − [ c         ]

by the Schur complement with one factorisation of K: Y = K⁻¹Jᵀ,
(J Y) T = J u + c, dx = u − Y T with u = −K⁻¹ g (the new multipliers directly). Unilateral constraints (cables: c ≤ 0, T ≥ 0) use an
active set. K is used exactly; only when its Cholesky factorisation fails (K indefinite) is each
indefinite element block projected to SPD for that iteration. Steps are globalised with a
backtracking line search on the l1 merit function E + Σ ν|c| (the energy when no constraint
is active).
"""
import time

import numpy as np

from ..errors import InvertedElementError, SolverDivergedError
from .assembly import StiffnessAssembler
from .linear import make_linear_solver
from .result import SolveResult


class Newton:
    """One Newton minimisation of a scene's potential energy at its current loads.

    Parameters
    ----------
    scene : Scene
        Body and components.
    tolerance : float
        Relative residual ‖free residual‖ / force scale at which to stop (and |c| / scale for
        constraints). The force scale is the largest of the elastic force norm, the external
        force norm, the constraint force norm and 1e-6 E L² (E the stiffest Young's modulus, L
        the bounding-box diagonal). Any tolerance is reachable: a residual at the round-off floor
        of the elastic forces, ‖r‖ ≤ :func:`roundoff_force` (about 1e-10 of 1e-6 E L² on coarse
        meshes, less on fine ones), also counts as converged. In float64 the relative residual
        itself reaches 1e-11 to 1e-12 on small loads (measured on SoftRobots' finger), so
        tolerances down to 1e-10 are met by the relative test alone.
    max_iterations : int
    linear_solver : {"auto", "pardiso", "splu"}
    hessian : {"auto", "exact", "projected", "shift"}
        ``auto`` uses the exact Hessian and, only when it is indefinite, projects every element
        block to SPD for that iteration; ``shift`` adds τ·diag(K) instead (τ = 1e-3, ×10 until
        the Cholesky factorisation succeeds); ``projected`` always projects; ``exact`` never
        does (Bunch–Kaufman solve of the indefinite system).
    """

    def __init__(self, scene, tolerance=1e-8, max_iterations=30, linear_solver="auto", hessian="auto",
                 max_backtracks=20):
        if hessian not in ("auto", "exact", "projected", "shift"):
            raise ValueError(f"hessian must be 'auto', 'exact', 'projected' or 'shift', got {hessian!r}")
        self.scene = scene
        self.body = scene.body
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.hessian_mode = hessian
        self.max_backtracks = int(max_backtracks)
        self.linear = make_linear_solver(linear_solver)
        self._assemblers = {}
        # Terms added by time integrators (inertia): PotentialForce-like objects that may also
        # define hessian_diagonal(x) -> (dofs, values) for a diagonal Hessian (mass / h²).
        self.extra_terms = []
        # Skip the exact Cholesky attempt in the first iteration and regularise at once (shift or
        # projection): for warm starts known to be off equilibrium, whose Hessian is indefinite,
        # it saves a failed factorisation and a symbolic re-analysis.
        self.regularize_first_iteration = False
        mats = self.body.materials.values()
        lo, hi = self.body.mesh.bounding_box()
        # Smallest force scale of the relative test, 1e-6 E L² (E the stiffest material, L the
        # bounding-box diagonal), so that a tiny load does not demand a tiny absolute residual.
        self._force_floor = 1e-6 * max(m.youngs_modulus for m in mats) * float(np.sum((hi - lo) ** 2))
        self._roundoff_force = roundoff_force(self.body)

    # ------------------------------------------------------------------ structure
    def _components(self):
        scene = self.scene
        return scene.energy_terms() + list(self.extra_terms), scene.constraints(), scene.fixed_regions()

    def _assembler_for(self, terms, constraints):
        """The stiffness pattern for the components in effect (cached per combination, so
        switching a cable between force and displacement control rebuilds nothing)."""
        owners = [t for t in terms + constraints if t.hessian_dofs() is not None]
        key = tuple(id(o) for o in owners)
        if key not in self._assemblers:
            self._assemblers[key] = (StiffnessAssembler(self.body, [o.hessian_dofs() for o in owners],
                                                        [o.hessian_structure() for o in owners]),
                                     {id(o): i for i, o in enumerate(owners)})
        assembler, self._block_index = self._assemblers[key]
        return assembler

    # ------------------------------------------------------------------ evaluation
    def _energy_gradient(self, x, terms):
        """Energy, gradient, elastic force norm and external force norm at positions x."""
        return self._evaluate(np.asarray(x, float) - self.body.rest_positions, terms)[:4]

    def _evaluate(self, u, terms):
        """As :meth:`_energy_gradient` at displacements u (set on the body at full precision),
        plus the positions x = X + u the terms were evaluated at."""
        body = self.body
        body.displacements = u
        x = body.positions
        energy = body.elastic_energy()
        g_el = body.elastic_gradient().ravel()
        g = g_el.copy()
        f_ext = 0.0
        for t in terms:
            energy += t.energy(x)
            d, v = t.gradient(x)
            g[d] += v
            f_ext += float(np.dot(v, v))
        return energy, g, float(np.linalg.norm(g_el)), np.sqrt(f_ext), x

    def _inverted(self):
        if self.body.allows_inversion:
            return False
        return bool((self.body.element_determinants() <= 0).any())

    # ------------------------------------------------------------------ solve
    def minimize(self, where: str = "") -> SolveResult:
        t0 = time.perf_counter()
        body = self.body
        terms, constraints, dirichlet = self._components()
        assembler = self._assembler_for(terms, constraints)
        # The unknowns are the displacements u = x − X: positions would quantise the solution to
        # ε|x| and the residual to ‖K‖ ε |x| (above tolerance 1e-10 on small loads).
        X = body.rest_positions
        u = body.displacements
        fixed = np.zeros(body.n_dofs, dtype=bool)
        for d in dirichlet:
            u[d.vertices] = d.targets - X[d.vertices]
            fixed[(3 * d.vertices[:, None] + np.arange(3)).ravel()] = True
        free = ~fixed
        pattern = assembler.reduced(free)
        if len(pattern.free) == 0:
            raise SolverDivergedError(f"{where}every vertex is fixed; nothing to solve")
        T = np.array([c.multiplier if c.active else 0.0 for c in constraints], dtype=float)
        active = np.array([c.active or not c.unilateral for c in constraints], dtype=bool)
        result = SolveResult()

        energy, g, g_el_norm, f_ext, x = self._evaluate(u, terms)
        if not np.isfinite(energy):
            raise InvertedElementError(f"{where}energy is not finite at the start of the solve")
        body.check_elements(where)  # e.g. prescribed targets that invert a corotational element

        def constraint_state(x):
            vals = np.array([c.value(x) for c in constraints], dtype=float)
            jacs = [c.jacobian(x) for c in constraints]
            return vals, jacs

        def residual(g, vals, jacs, T, active):
            r = g.copy()
            f_c = 0.0
            for i, (d, v) in enumerate(jacs):
                if active[i]:
                    r[d] += T[i] * v
                    f_c += abs(T[i]) * float(np.linalg.norm(v))
            scale = max(g_el_norm, f_ext, f_c, self._force_floor)
            rel = float(np.linalg.norm(r[free])) / scale
            self._roundoff_rel = self._roundoff_force / scale   # the round-off floor, relative
            cviol = max([abs(vals[i]) / constraints[i].scale() for i in range(len(vals)) if active[i]], default=0.0)
            return r, rel, cviol

        vals, jacs = constraint_state(x)
        for i, c in enumerate(constraints):  # a slack cable pulled too far becomes taut
            if c.unilateral and not active[i] and vals[i] > 0:
                active[i] = True
        r, rel, cviol = residual(g, vals, jacs, T, active)
        result.residual_history.append(max(rel, cviol))

        for it in range(self.max_iterations + 1):
            if rel <= max(self.tolerance, self._roundoff_rel) and cviol <= max(self.tolerance, 64 * np.finfo(float).eps):
                result.converged = True
                break
            if it == self.max_iterations:
                break
            # ---- linearised system
            body.compute_element_hessians()
            data = assembler.element_data()
            self._add_blocks(assembler, data, x, terms, constraints, T, active)
            K = pattern.matrix(data)
            exact_ok = self.hessian_mode != "projected" and not (it == 0 and self.regularize_first_iteration)
            fact = self.linear.factorize(K, pattern.id) if exact_ok else None
            if fact is None or fact.solve is None or (fact.negative_eigenvalues or 0) > 0:
                if self.hessian_mode == "exact":
                    fact = self.linear.factorize(K, pattern.id, indefinite=True)
                elif self.hessian_mode == "shift":  # Levenberg-Marquardt: K + τ diag(K)
                    diag = data[assembler.diagonal_slots]
                    tau = 1e-3
                    while fact is None or fact.solve is None or (fact.negative_eigenvalues or 0) > 0:
                        shifted = data.copy()
                        shifted[assembler.diagonal_slots] += tau * np.abs(diag)
                        fact = self.linear.factorize(pattern.matrix(shifted), pattern.id)
                        tau *= 10.0
                        if tau > 1e6:
                            raise SolverDivergedError(f"{where}no SPD shift of the Hessian found", result.residual_history)
                    result.projected_iterations += 1
                else:  # indefinite: project each element block to SPD for this iteration
                    data = assembler.element_data(body.projected_element_hessians())
                    self._add_blocks(assembler, data, x, terms, constraints, T, active)
                    K = pattern.matrix(data)
                    fact = self.linear.factorize(K, pattern.id)
                    if fact.solve is None:  # semi-definite after projection: pivot instead
                        fact = self.linear.factorize(K, pattern.id, indefinite=True)
                    result.projected_iterations += 1
            dx, T_new, active = self._kkt_step(fact, g, free, vals, jacs, constraints, active)
            dT = T_new - T
            if not (np.all(np.isfinite(dx)) and np.all(np.isfinite(dT))):
                raise SolverDivergedError(f"{where}linear solve produced non-finite values at Newton iteration "
                                          f"{it}", result.residual_history)
            # ---- line search on the l1 merit φ = E + Σ ν_i |c_i| (ν_i > |T_i|), for which the
            # Newton step is a descent direction when K is SPD: Dφ = g·dx − Σ ν_i |c_i| < 0.
            nu = 2.0 * np.abs(T_new) + 1e-300
            on = active.astype(float)
            merit0 = energy + float(np.sum(on * nu * np.abs(vals)))
            dmerit = float(np.dot(g, dx)) - float(np.sum(on * nu * np.abs(vals)))
            alpha, accepted, inverted_trials = 1.0, False, 0
            for _ in range(self.max_backtracks):
                ut = u + alpha * dx.reshape(-1, 3)
                Tt = T + alpha * dT
                et, gt, g_el_norm_t, f_ext_t, xt = self._evaluate(ut, terms)
                inverted = np.isfinite(et) and self._inverted()
                inverted_trials += bool(inverted)
                if np.isfinite(et) and not inverted:
                    g_el_norm, f_ext = g_el_norm_t, f_ext_t
                    vt, jt = constraint_state(xt)
                    rt, relt, cvt = residual(gt, vt, jt, Tt, active)
                    merit = et + float(np.sum(on * nu * np.abs(vt)))
                    # near the solution (relative residual below 1e-4, where Newton converges
                    # quadratically) energy differences drown in round-off: accept any step that
                    # reduces the residual there, or where the predicted decrease is below the
                    # round-off of the energy itself
                    roundoff = -alpha * dmerit <= 1e-10 * max(abs(merit0), abs(merit))
                    if merit <= merit0 + 1e-4 * alpha * dmerit or ((max(rel, cviol) < 1e-4 or roundoff) and
                                                                     max(relt, cvt) < max(rel, cviol)):
                        accepted = True
                        break
                alpha *= 0.5
            if not accepted:
                body.displacements = u
                why = ""
                if inverted_trials:
                    J = body.element_determinants()
                    why = (f"; {inverted_trials} of {self.max_backtracks} trial steps inverted an element, which "
                           f"the {body.model_name} model cannot represent (smallest det F now {J.min():.3g}, "
                           f"element {int(np.argmin(J))}): elements are collapsing; the stable_neo_hookean "
                           "model resists collapse and survives inversion")
                raise SolverDivergedError(f"{where}line search failed at Newton iteration {it} "
                                          f"(relative residual {rel:.3e}){why}", result.residual_history)
            u, x, T, energy, g = ut, xt, Tt, et, gt
            vals, jacs, r, rel, cviol = vt, jt, rt, relt, cvt
            for i, c in enumerate(constraints):  # slack constraints that became violated
                if c.unilateral and not active[i] and vals[i] > 0:
                    active[i] = True
                    r, rel, cviol = residual(g, vals, jacs, T, active)
            result.iterations += 1
            result.residual_history.append(max(rel, cviol))

        body.displacements = u
        result.energy = float(energy)
        result.time = time.perf_counter() - t0
        for i, c in enumerate(constraints):
            c.multiplier = float(T[i]) if active[i] else 0.0
            c.active = bool(active[i])
            result.multipliers[getattr(c, "name", f"constraint{i}")] = c.multiplier
        if not result.converged:
            raise SolverDivergedError(
                f"{where}Newton did not converge in {self.max_iterations} iterations "
                f"(relative residual {result.residual_history[-1]:.3e}, tolerance {self.tolerance:.1e})",
                result.residual_history)
        return result

    def _add_blocks(self, assembler, data, x, terms, constraints, T, active):
        for t in terms:
            if hasattr(t, "hessian_diagonal"):
                d, v = t.hessian_diagonal(x)
                data[assembler.diagonal_slots[d]] += v
            if t.hessian_dofs() is not None:
                H = t.hessian(x)
                if H is not None:
                    assembler.add_block(data, self._block_index[id(t)], H)
        for i, c in enumerate(constraints):
            if active[i] and c.hessian_dofs() is not None and T[i] != 0.0:
                H = c.hessian(x)
                if H is not None:
                    assembler.add_block(data, self._block_index[id(c)], T[i] * H)

    def _kkt_step(self, fact, g, free, vals, jacs, constraints, active):
        """Newton step dx (over all dofs) and the new multipliers T, with the active set updated
        for unilateral constraints whose multiplier would turn negative: K dx = −g − Jᵀ T,
        J dx = −c on the active set, T = 0 elsewhere."""
        n_free = int(free.sum())
        k = len(constraints)
        Jf = np.zeros((k, len(g)))
        for i, (d, v) in enumerate(jacs):
            Jf[i, d] += v
        Jf = Jf[:, free]
        sol = fact.solve(np.column_stack([-g[free], Jf.T])).reshape(n_free, k + 1)  # one multi-RHS solve
        u, Y = sol[:, 0], sol[:, 1:]
        active = active.copy()
        T = np.zeros(k)
        for _ in range(k + 1):
            idx = np.flatnonzero(active)
            T[:] = 0.0
            if len(idx):
                T[idx] = np.linalg.solve(Jf[idx] @ Y[:, idx], Jf[idx] @ u + vals[idx])
            negative = [i for i in idx if constraints[i].unilateral and T[i] < 0]
            if not negative:
                break
            active[negative] = False
        dx = np.zeros(len(g))
        dx[free] = u - Y @ T
        return dx, T, active


def roundoff_force(body) -> float:
    """Round-off floor of the elastic force residual of ``body``, N.

    The elastic force at a vertex is a sum of element terms V_e P_e B_e, and the stress P is
    itself a difference of terms of size μ + λ' (λ' = λ + μ) that cancel at small strain, so
    float64 round-off leaves ε V_e (μ_e + λ'_e) |B_e,a| per element and vertex. The floor is
    ε ‖Σ_e V_e (μ_e + λ'_e) |B_e,a|‖ over the vertices a (ε machine epsilon of float64, or of
    float32 when the kernels run in single precision): measured residuals of converged solves
    stall at 0.2-0.3 of it.
    """
    B = body.B.to_numpy().astype(np.float64)                      # (m, 4, 3), 1/m
    weight = body.rest_volumes * (2.0 * body._mu + body._lam)     # V (μ + λ'), N·m
    per_vertex = np.bincount(body.mesh.tets.ravel(), (weight[:, None] * np.linalg.norm(B, axis=2)).ravel(),
                             minlength=body.n_vertices)
    return float(np.finfo(body.dtype).eps * np.linalg.norm(per_vertex))
