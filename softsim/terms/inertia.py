"""Inertia of a backward-Euler step, with mass-proportional Rayleigh damping, as a term."""
import numpy as np
import scipy.sparse as sp

from .base import ALL_DOFS, Term
from .operator import Operator
from .pattern import DiagonalPattern, Pattern


class InertiaTerm(Term):
    """1/(2h²) ‖x − x̃‖²_M + α/(2h) ‖x − xₙ‖²_M, J (x̃ = xₙ + h vₙ, M the mass matrix).

    Hessian M (1/h² + α/h), N/m: diagonal for lumped masses, the sparsity of the consistent mass
    matrix otherwise. Zero until :meth:`set_step` gives xₙ, vₙ, h and α.

    Parameters
    ----------
    masses : (n,) array or (n, n) sparse matrix
        Lumped vertex masses, kg (``body.masses``), or a vertex mass matrix, kg, such as the
        consistent one of :meth:`SoftBody.mass_matrix <softsim.body.SoftBody.mass_matrix>` (the
        same for each axis: the dof matrix is ``kron(M, I₃)``).
    """

    def __init__(self, masses):
        if sp.issparse(masses):
            M = sp.kron(sp.csr_matrix(masses), sp.identity(3), format="csr")
            M.sum_duplicates()
            M.sort_indices()
            self.M, self.m = M, None
            upper = sp.triu(M, format="coo")
            self._upper = (upper.row.astype(np.int64), upper.col.astype(np.int64), upper.data.copy())
            n = M.shape[0]
            self.dofs = ALL_DOFS
            self._pattern = Pattern(self._upper[0], self._upper[1])
        else:
            self.M = None
            self.m = np.repeat(np.asarray(masses, float), 3)
            n = len(self.m)
            self.dofs = ALL_DOFS     # a dense gradient (g[:] += values: no index arrays)
            self._pattern = DiagonalPattern(np.arange(n))
        self._n = n
        self.x_n = self.x_pred = None
        self.c_inertia = self.c_damping = 0.0
        self._cache = None   # (x, energy, gradient) of the last point evaluated

    def _mass_times(self, v):
        return self.m * v if self.M is None else self.M @ v

    def set_step(self, x_n, v_n, dt, alpha):
        """Start a step from positions ``x_n`` (m) with velocities ``v_n`` (m/s), length ``dt`` (s),
        mass damping ``alpha`` (1/s)."""
        self.x_n = x_n.ravel().copy()
        self.x_pred = (x_n + dt * v_n).ravel()
        self._cache = None
        self.c_inertia, self.c_damping = 1.0 / dt ** 2, alpha / dt

    def _evaluate(self, x):
        """(energy, gradient) at x, once per x (the solver asks for both at each point)."""
        c = self._cache
        if c is not None and np.array_equal(c[0], x):
            return c[1], c[2]
        a, b = x.ravel() - self.x_pred, x.ravel() - self.x_n
        ma, mb = self._mass_times(a), self._mass_times(b)
        energy = 0.5 * float(self.c_inertia * np.dot(ma, a) + self.c_damping * np.dot(mb, b))
        gradient = self.c_inertia * ma + self.c_damping * mb
        gradient.setflags(write=False)
        self._cache = (np.array(x, copy=True), energy, gradient)
        return energy, gradient

    def energy(self, x):
        if self.x_n is None:
            return 0.0
        return self._evaluate(x)[0]

    def gradient(self, x):
        if self.x_n is None:
            return self.dofs, np.zeros(self._n)
        return self.dofs, self._evaluate(x)[1]

    def pattern(self):
        return self._pattern

    def hessian(self, x, project=False):
        if self.M is None:
            return self.m * (self.c_inertia + self.c_damping)
        return self._upper[2] * (self.c_inertia + self.c_damping)

    def hessian_operator(self, x):
        """M (1/h² + α/h) as an operator."""
        return Operator(self._n, lambda v: (self.c_inertia + self.c_damping) * self._mass_times(np.asarray(v, float)))
