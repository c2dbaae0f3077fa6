"""Stiffness-proportional Rayleigh damping of a backward-Euler step, as a term."""
import numpy as np
import scipy.sparse as sp

from .base import ALL_DOFS, Term
from .pattern import Assembled, ElementPattern


class RayleighDampingTerm(Term):
    """β/(2h) (x − xₙ)ᵀ Kₙ (x − xₙ), J, with Kₙ the corotated rest stiffness at xₙ.

    Each element's rest-state stiffness K⁰ₑ (linear elasticity, positive semi-definite) is turned
    by the element's polar rotation Rₑ at xₙ, Kₙ = Σₑ Qₑ K⁰ₑ Qₑᵀ with Qₑ = diag(Rₑ, Rₑ, Rₑ, Rₑ) —
    the matrix SOFA's corotational force field hands its Rayleigh damping. Kₙ is positive
    semi-definite whatever Hessian regularisation the solver uses (the tangent stiffness at xₙ
    is indefinite where elements are compressed or buckle, and as a damping matrix it would add
    energy to those modes), and rigid motions of the current configuration stay undamped to
    first order. Kₙ is gathered once per step (:meth:`begin_solve`, at xₙ: one corotation kernel
    and one gather) into the stiffness pattern the term is bound to; its Hessian β/h Kₙ is
    added to the solver's matrix as a whole.

    Parameters
    ----------
    body : SoftBody
    """

    def __init__(self, body):
        self.body = body
        self.scale = 0.0
        self.x_n = None
        self.K_data = None
        self._assembly = None
        self._upper = self._diag = None
        self._pattern = None

    def set_step(self, x_n, scale):
        """Start a step at ``x_n`` (m) with ``scale`` = β/h (dimensionless: β in s, h in s)."""
        self.x_n = x_n.ravel().copy()
        self.scale = float(scale)
        self.K_data = None

    def corotated_stiffness(self):
        """Element blocks Qₑ K⁰ₑ Qₑᵀ at the body's current positions, (m, 12, 12) N/m ((m, 30, 30)
        for quadratic elements, one rotation per element)."""
        return self.body.corotated_rest_hessians()

    # ------------------------------------------------------------------ Term
    def bind(self, assembly):
        if assembly is not self._assembly:
            self._assembly = assembly
            self.K_data = None

    def begin_solve(self, x):
        """Take Kₙ at the start of the step (the body is at xₙ)."""
        if self.scale and self.K_data is None and self._assembly is not None:
            self.set_matrix(self._assembly, self._assembly.gather(self.body.compute_corotated_rest_hessians()))

    def set_matrix(self, assembly, data):
        """Use ``data`` (values in the layout of ``assembly``'s pattern) as Kₙ."""
        self.K_data = data.copy()
        n = len(assembly.indptr) - 1
        self._upper = sp.csr_matrix((self.K_data, assembly.cols, assembly.indptr), shape=(n, n))
        self._diag = np.zeros(n)
        self._diag[assembly.rows[assembly.diagonal_slots]] = self.K_data[assembly.diagonal_slots]

    def _matvec(self, u):
        """Kₙ u from the upper triangle: U u + Uᵀ u − diag(U) u."""
        return self._upper @ u + self._upper.T @ u - self._diag * u

    def energy(self, x):
        if self.K_data is None:
            return 0.0
        u = x.ravel() - self.x_n
        return 0.5 * self.scale * float(np.dot(u, self._matvec(u)))

    def gradient(self, x):
        if self.K_data is None:
            u = x.ravel() - (self.x_n if self.x_n is not None else x.ravel())
            if self.scale and np.any(u):
                raise RuntimeError("stiffness damping evaluated away from x_n before its matrix was assembled")
            return ALL_DOFS, np.zeros_like(u)
        u = x.ravel() - self.x_n
        return ALL_DOFS, self.scale * self._matvec(u)

    def pattern(self):
        if self._pattern is None:
            self._pattern = ElementPattern(self.body.mesh.tets, self.body.n_dofs)
        return self._pattern

    def hessian(self, x, project=False):
        if not self.scale or self.K_data is None:
            return None
        return Assembled(self.scale * self.K_data)
