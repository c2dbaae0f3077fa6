"""The KKT system of a solved equilibrium, for any right-hand side (forward) or output (adjoint).

With K the Hessian on the free dofs (:class:`~.system.EquilibriumSystem`) and J the Jacobian of
the held constraints on them, the derivative of the equilibrium in parameters p solves

    [ K  Jᵀ ] [ ∂x/∂p ]     [ ∂r/∂p ]
    [ J  0  ] [ ∂T/∂p ] = − [ ∂c/∂p ]

(:mod:`.equilibrium`). Forward (:meth:`EquilibriumKKT.solve`), by the Schur complement on the
held constraints as the Newton step: Y = K⁻¹Jᵀ, S = J Y, U = −K⁻¹ ∂r/∂p,
∂T/∂p = S⁻¹(J U + ∂c/∂p), ∂x/∂p = U − Y ∂T/∂p; one multi-right-hand-side solve with K for the
first call (Y and U together), one per later call. Adjoint (:meth:`EquilibriumKKT.adjoint`), for
outputs y = A ∂x/∂p + B ∂T/∂p (few outputs, many parameters): the matrix is symmetric, so
∂y/∂p = −(Λ_xᵀ ∂r/∂p + Λ_Tᵀ ∂c/∂p) with [K Jᵀ; J 0] [Λ_x; Λ_T] = [Aᵀ; Bᵀ]:
Λ_T = S⁻¹(J K⁻¹Aᵀ − Bᵀ), Λ_x = K⁻¹Aᵀ − Y Λ_T, one solve per output row.

:func:`equilibrium_kkt` holds the problem's active constraints (what a parameter study of a
scene at its settings needs: a calibration's material and density derivatives);
:func:`~.equilibrium.equilibrium_sensitivity` builds one with the held set its actuator inputs
imply.
"""
import numpy as np

from .system import EquilibriumSystem


class EquilibriumKKT:
    """The equilibrium's KKT system with the held constraints ``jacobian`` (see the module docstring).

    Parameters
    ----------
    system : EquilibriumSystem
    jacobian : (k, 3 n) ndarray
        The held constraints' gradients over all dofs (rows may be zero-length: k = 0).

    Attributes
    ----------
    n_dofs : int
    free : ndarray
        The free dofs (:attr:`EquilibriumSystem.free`).
    """

    def __init__(self, system: EquilibriumSystem, jacobian):
        self.system = system
        self.n_dofs = system.scene.body.n_dofs
        jacobian = np.asarray(jacobian, float).reshape(-1, self.n_dofs)
        self.free = system.free
        self.J = np.ascontiguousarray(jacobian[:, self.free])
        self.k, self.f = self.J.shape[0], self.J.shape[1]
        self._Y = self._S = None

    def _with_Y(self, R):
        """K⁻¹ R, computing Y = K⁻¹Jᵀ in the same solve the first time."""
        if self._Y is not None or self.k == 0:
            if self.k == 0:
                self._Y, self._S = np.zeros((self.f, 0)), np.zeros((0, 0))
            return self.system.solve(R) if R.shape[1] else np.zeros_like(R)
        Z = self.system.solve(np.column_stack([self.J.T, R]))
        self._Y, self._S = Z[:, :self.k], self.J @ Z[:, :self.k]
        return Z[:, self.k:]

    def _over_all_dofs(self, Z):
        out = np.zeros((self.n_dofs, Z.shape[1]))
        out[self.free] = Z
        return out

    def solve(self, dr_dp, dc_dp=None):
        """∂x/∂p (3 n, q) over all dofs (zero on fixed ones) and ∂T/∂p (k, q).

        Parameters
        ----------
        dr_dp : (3 n,) or (3 n, q) array
            ∂(residual)/∂p over all dofs (fixed dofs' rows ignored), N per unit p.
        dc_dp : (k,) or (k, q) array, optional
            ∂(held constraint values)/∂p (default 0: material parameters do not move them).
        """
        b = np.asarray(dr_dp, float)
        single = b.ndim == 1
        b = b.reshape(self.n_dofs, -1)
        q = b.shape[1]
        U = self._with_Y(np.ascontiguousarray(-b[self.free]))
        dT = np.zeros((self.k, q))
        if self.k:
            c = np.zeros((self.k, q)) if dc_dp is None else np.asarray(dc_dp, float).reshape(self.k, q)
            dT = np.linalg.solve(self._S, self.J @ U + c)
            U = U - self._Y @ dT
        dx = self._over_all_dofs(U)
        return (dx[:, 0], dT[:, 0]) if single else (dx, dT)

    def adjoint(self, A, B=None):
        """Adjoint vectors of outputs y = A ∂x/∂p + B ∂T/∂p: Λ_x (3 n, o) over all dofs and
        Λ_T (k, o), with ``∂y/∂p = −(Λ_xᵀ ∂r/∂p + Λ_Tᵀ ∂c/∂p)`` for any parameter.

        Parameters
        ----------
        A : (o, 3 n) array or sparse matrix
            The outputs' derivatives in the positions (e.g. :meth:`EmbeddedPoints.jacobian`).
        B : (o, k) array, optional
            Their derivatives in the held constraints' multipliers (default 0).
        """
        At = np.asarray(A.T.todense() if hasattr(A, "todense") else np.asarray(A, float).T, float)
        At = At.reshape(self.n_dofs, -1)
        o = At.shape[1]
        a = self._with_Y(np.ascontiguousarray(At[self.free]))
        t = np.zeros((self.k, o))
        if self.k:
            Bt = np.zeros((self.k, o)) if B is None else np.asarray(B, float).reshape(o, self.k).T
            t = np.linalg.solve(self._S, self.J @ a - Bt)
            a = a - self._Y @ t
        return self._over_all_dofs(a), t


def equilibrium_kkt(scene, reuse=True, newton=None, tolerance=1e-11) -> EquilibriumKKT:
    """The KKT system of the scene's current (solved) equilibrium with every active constraint of
    its problem held (cables at a shortening, cavities at a volume); ``reuse``, ``newton`` and
    ``tolerance`` as :class:`~.system.EquilibriumSystem`. ``.solve(dr_dp, dc_dp)`` and
    ``.adjoint(A, B)`` (:class:`EquilibriumKKT`); the held constraints are ``.constraints``."""
    system = EquilibriumSystem(scene, reuse=reuse, newton=newton, tolerance=tolerance)
    held = [c for c, act in zip(system.problem.constraints, system.active) if act]
    J = np.zeros((len(held), scene.body.n_dofs))
    for r, c in enumerate(held):
        d, v = c.jacobian(system.x)
        np.add.at(J[r], d, v)
    kkt = EquilibriumKKT(system, J)
    kkt.constraints = held
    return kkt
