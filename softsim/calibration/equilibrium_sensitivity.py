"""Sensitivities of a static equilibrium by the implicit function theorem (and its adjoint).

At a converged static solve the KKT conditions on the free dofs hold,

    r(x, T; p) = ∇Φ(x; p) + Σ_i T_i ∇c_i(x) = 0,     c_i(x; p) = 0  (active constraints),

Dirichlet dofs fixed. Differentiating in a parameter p (a material constant, an actuator
setting) gives one linear solve with the equilibrium's KKT matrix::

    [ K   Jᵀ ] [ dx/dp ]     [ ∂r/∂p ]
    [ J   0  ] [ dT/dp ] = − [ ∂c/∂p ],      K = ∇²Φ + Σ_i T_i ∇²c_i,  J = [∇c_i]ᵀ

(free dofs only; dx = 0 on fixed dofs). :class:`EquilibriumSensitivity` assembles the exact K at
the equilibrium once, factorises it with a direct solver and solves any number of right-hand
sides by the Schur complement on the active constraints (Y = K⁻¹Jᵀ, S = J Y) — the same
elimination as the Newton step (:meth:`softsim.solver.problem.Problem.kkt_step`). The adjoint
form for outputs y = G x (few outputs, many parameters) solves the symmetric system once per
output row: dy/dp = −Λᵀ [∂r/∂p; ∂c/∂p] with [K Jᵀ; J 0] Λ = [Gᵀ; 0].

The factorisation is of the exact Hessian at the converged point (the solver's own last one is
of the previous iterate, and may be shifted or projected), so the derivatives are exact to the
solve's tolerance; it costs one factorisation, about one Newton iteration.
"""
import numpy as np

from ..solver.linear import make_linear_solver


class EquilibriumSensitivity:
    """The KKT system of the scene's current equilibrium, factorised once.

    Parameters
    ----------
    scene : Scene
        At a converged static equilibrium (call ``scene.solve_static()`` first).
    linear_solver : str
        A direct solver of :func:`softsim.solver.make_linear_solver` (default ``"auto"``).

    Attributes
    ----------
    free : (3 n,) bool array
        The free dofs (not held by a fixed region).
    constraints : list
        The active constraints (displacement-controlled cables, volume-controlled cavities).
    jacobian : (c, n_free) array
        Their gradients on the free dofs.
    """

    def __init__(self, scene, linear_solver="auto"):
        self.scene = scene
        problem = scene.static_solver.newton.problem
        _, T, active = problem.begin("sensitivity: ")
        try:
            x = scene.body.positions
            data = problem.assemble(x, T, active)
            K = problem.matrix(data)
            self.free = problem.free.copy()
            constraints = [c for c, a in zip(problem.constraints, active) if a]
            n = scene.body.n_dofs
            Jf = np.zeros((len(constraints), n))
            for i, c in enumerate(constraints):
                d, v = c.jacobian(x)
                Jf[i, d] += v
            self.constraints, self.jacobian = constraints, Jf[:, self.free]
            solver = make_linear_solver(linear_solver)
            fact = solver.factorize(K, problem.pattern.id)
            if fact.solve is None or (fact.negative_eigenvalues or 0) > 0:
                # K indefinite on the whole space (a stable equilibrium needs it positive only on
                # the constraints' tangent space): a symmetric indefinite factorisation
                fact = solver.factorize(K, problem.pattern.id, indefinite=True)
            if fact.solve is None:
                raise np.linalg.LinAlgError("the equilibrium's stiffness matrix is singular: the sensitivities are "
                                            "undefined (is the body held by a fixed region or a constraint?)")
            self._fact = fact
        finally:
            problem.end_solve()
        self.n_free = int(self.free.sum())
        k = len(self.constraints)
        if k:
            self._Y = self._fact.solve(self.jacobian.T.copy()).reshape(self.n_free, k)
            self._S = self.jacobian @ self._Y
        self.factorizations = 1

    def solve(self, dr_dp, dc_dp=None):
        """dx/dp (3 n, q) over all dofs and dT/dp (c, q) for q parameters.

        Parameters
        ----------
        dr_dp : (3 n,) or (3 n, q) array
            ∂(KKT residual)/∂p over all dofs (the fixed dofs' rows are ignored), N per unit p.
        dc_dp : (c,) or (c, q) array, optional
            ∂(active constraint values)/∂p (default 0: material parameters do not move them).
        """
        b = np.asarray(dr_dp, float)
        single = b.ndim == 1
        b = b.reshape(len(b), -1)
        q = b.shape[1]
        u = self._fact.solve(np.ascontiguousarray(-b[self.free])).reshape(self.n_free, q)
        k = len(self.constraints)
        dT = np.zeros((k, q))
        if k:
            c = np.zeros((k, q)) if dc_dp is None else np.asarray(dc_dp, float).reshape(k, q)
            dT = np.linalg.solve(self._S, self.jacobian @ u + c)
            u = u - self._Y @ dT
        dx = np.zeros((len(b), q))
        dx[self.free] = u
        return (dx[:, 0], dT[:, 0]) if single else (dx, dT)

    def adjoint(self, G):
        """Adjoint vectors of outputs y = G x (G (o, 3 n), dense or sparse): Λ_x (3 n, o) and
        Λ_T (c, o) with ``dy/dp = −(Λ_xᵀ ∂r/∂p + Λ_Tᵀ ∂c/∂p)`` for any parameter. One solve per
        output row, so this is the cheaper form when outputs are fewer than parameters."""
        Gt = np.asarray(G.T.todense() if hasattr(G, "todense") else np.asarray(G).T, float)
        o = Gt.shape[1]
        # [K Jᵀ; J 0] [a; t] = [Gᵀ_free; 0]: a = K⁻¹(G_free − Jᵀ t), t = S⁻¹ J K⁻¹ G_free
        a = self._fact.solve(np.ascontiguousarray(Gt[self.free])).reshape(self.n_free, o)
        k = len(self.constraints)
        t = np.zeros((k, o))
        if k:
            t = np.linalg.solve(self._S, self.jacobian @ a)
            a = a - self._Y @ t
        lam = np.zeros((Gt.shape[0], o))
        lam[self.free] = a
        return lam, t
