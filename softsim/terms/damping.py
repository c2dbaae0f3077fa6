"""Stiffness-proportional Rayleigh damping of a backward-Euler step, as a term."""
import numpy as np
import scipy.sparse as sp

from .base import ALL_DOFS, Term
from .operator import ElementStiffnessOperator, Operator
from .pattern import Assembled, ElementBlocks, ElementPattern


class RayleighDampingTerm(Term):
    """β/(2h) (x − xₙ)ᵀ Kₙ (x − xₙ), J, with Kₙ the corotated rest stiffness at xₙ.

    Each element's rest-state stiffness K⁰ₑ (linear elasticity, positive semi-definite) is turned
    by the element's polar rotation Rₑ at xₙ, Kₙ = Σₑ Qₑ K⁰ₑ Qₑᵀ with Qₑ = diag(Rₑ, Rₑ, Rₑ, Rₑ) —
    the matrix SOFA's corotational force field hands its Rayleigh damping. Kₙ is positive
    semi-definite whatever Hessian regularisation the solver uses (the tangent stiffness at xₙ
    is indefinite where elements are compressed or buckle, and as a damping matrix it would add
    energy to those modes), and rigid motions of the current configuration stay undamped to
    first order.

    Linear tets (``body.element.has_rotation_kernels``): the rotations Rₑ are computed once per step
    (:meth:`begin_solve`, at xₙ: one small kernel), and the energy and gradient are matrix-free,
    one kernel over the elements (Qₑ K⁰ₑ Qₑᵀ (x − xₙ)ₑ) and the fixed-order gather; Kₙ itself is
    assembled only when the solver asks for the Hessian (a fresh factorisation: a stale-Hessian
    Newton that reuses its factorisation never does), from the stored rotations, at most once
    per step. Quadratic elements: Kₙ is gathered once per step (one corotation kernel and one
    gather) and applied as a sparse matrix.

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
        self._rotations = None          # element rotations at x_n (linear tets), Taichi (m, 3, 3)
        self._blocks = None             # Qₑ K⁰ₑ Qₑᵀ at x_n in the term's own buffer, once asked for
        self._stiffness = None          # the same as per-element stiffnesses C (matrix-free products)
        self._matrix_free = bool(body.element.has_rotation_kernels)
        self._cache = None              # (x, energy, gradient) of the last evaluation
        self._by_matrix = False         # set_matrix gave Kₙ: energy and gradient use that matrix

    def set_step(self, x_n, scale):
        """Start a step at ``x_n`` (m) with ``scale`` = β/h (dimensionless: β in s, h in s)."""
        self.x_n = x_n.ravel().copy()
        self.scale = float(scale)
        self.K_data = None
        self._rotations = None
        self._blocks = None
        self._stiffness = None
        self._cache = None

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
        """Take Kₙ at the start of the step (the body is at xₙ): its element rotations (linear
        tets), or the gathered matrix (quadratic elements)."""
        if not self.scale:
            return
        if self._matrix_free:
            if self._rotations is None:
                self._blocks = self._stiffness = None
                self._rotations = self._rotation_buffer = self.body.compute_element_rotations(
                    getattr(self, "_rotation_buffer", None))
                self._reference = self.body.device_displacements(
                    self.x_n.reshape(-1, 3) - self.body.rest_positions, getattr(self, "_reference", None))
        elif self.K_data is None and self._assembly is not None:
            self.set_matrix(self._assembly, self._assembly.gather(self.body.compute_corotated_rest_hessians()))

    def set_matrix(self, assembly, data):
        """Use ``data`` (values in the layout of ``assembly``'s pattern) as Kₙ (the energy and
        gradient then use this matrix)."""
        self.K_data = data.copy()
        n = len(assembly.indptr) - 1
        self._upper = sp.csr_matrix((self.K_data, assembly.cols, assembly.indptr), shape=(n, n))
        self._diag = np.zeros(n)
        self._diag[assembly.rows[assembly.diagonal_slots]] = self.K_data[assembly.diagonal_slots]
        self._cache = None
        self._by_matrix = True

    def stiffness_matrix(self) -> sp.csr_matrix:
        """Kₙ of this step over all dofs (symmetric, N/m): for tests and diagnostics."""
        data = self._assembled_data()
        a = self._assembly
        n = len(a.indptr) - 1
        U = sp.csr_matrix((data, a.cols, a.indptr), shape=(n, n))
        return (U + sp.triu(U, 1).T).tocsr()

    def _assembled_data(self):
        """Kₙ's values in the bound pattern (gathered once per step, from the stored rotations)."""
        if self.K_data is None:
            rotations = self._rotations if self._matrix_free else None
            data = self._assembly.gather(self.body.compute_corotated_rest_hessians(rotations))
            self.K_data = data
        return self.K_data

    def _matvec(self, u):
        """Kₙ u from the upper triangle: U u + Uᵀ u − diag(U) u."""
        return self._upper @ u + self._upper.T @ u - self._diag * u

    def _evaluate(self, x):
        """(energy, gradient) at x, once per x (the solver asks for both at each point)."""
        c = self._cache
        if c is not None and np.array_equal(c[0], x):
            return c[1], c[2]
        if np.array_equal(x.ravel(), self.x_n):   # at x_n (every step's start): zero, no kernel
            energy, g = 0.0, np.zeros(len(self.x_n))
        elif self._by_matrix or not self._matrix_free:
            u = x.ravel() - self.x_n
            g = self.scale * self._matvec(u)
            energy = 0.5 * float(np.dot(u, g))
        else:   # matrix-free, at the body's positions (the solver has set x on the body already)
            if not np.array_equal(x, self.body._positions):
                self.body.positions = x
            energy, g = self.body.element.rest_product(self._reference, self._rotations, self.scale)
        self._cache = (np.array(x, copy=True), energy, g)
        return energy, g

    def _ready(self):
        if self._matrix_free and not self._by_matrix:
            return self._rotations is not None
        return self.K_data is not None

    def energy(self, x):
        if not self.scale or not self._ready():
            return 0.0
        return self._evaluate(x)[0]

    def gradient(self, x):
        if not self.scale or not self._ready():
            u = x.ravel() - (self.x_n if self.x_n is not None else x.ravel())
            if self.scale and np.any(u):
                raise RuntimeError("stiffness damping evaluated away from x_n before its matrix was assembled")
            return ALL_DOFS, np.zeros_like(u)
        return ALL_DOFS, self._evaluate(x)[1]

    def hessian_operator(self, x):
        """β/h Kₙ as an operator: per-element stiffnesses of the body's element from the stored
        rotations (linear tets; fused with the elastic term's), else products with the gathered Kₙ."""
        if self.scale and self._ready() and self._matrix_free and not self._by_matrix:
            return ElementStiffnessOperator(self.body.element, self._rest_stiffness, self.scale)
        return Operator(self.body.n_dofs, self._product)

    def _product(self, v):
        """β/h Kₙ v: matrix-free from the stored rotations (linear tets), else with the gathered Kₙ."""
        v = np.asarray(v, float)
        if not self.scale or not self._ready():
            return np.zeros_like(v)
        if self._matrix_free and not self._by_matrix:
            return self.scale * self.body.element.stress_product(v, self._rest_stiffness())
        if not self._by_matrix:
            self.set_matrix(self._assembly, self._assembled_data())
        return self.scale * self._matvec(v)

    def _rest_stiffness(self):
        """Kₙ as per-element stiffnesses C (linear tets), from the stored rotations, once per step."""
        if self._stiffness is None:
            buffer = getattr(self, "_stiffness_buffer", None)
            if buffer is None:
                buffer = self._stiffness_buffer = self.body.element.stiffness_buffer()
            self._stiffness = self.body.element.rotated_rest_stiffness(self._rotations, out=buffer)
        return self._stiffness

    def pattern(self):
        if self._pattern is None:
            self._pattern = ElementPattern(self.body.mesh.tets, self.body.n_dofs)
        return self._pattern

    def hessian(self, x, project=False):
        if not self.scale or not self._ready():
            return None
        if self._matrix_free and not self._by_matrix:
            if self.K_data is None:     # not gathered: the blocks join the elastic gather
                if self._blocks is None:   # computed once per step, in the term's own buffer
                    buffer = getattr(self, "_block_buffer", None)
                    if buffer is None:
                        import taichi as ti
                        buffer = self._block_buffer = ti.ndarray(self.body.elem_hess.dtype,
                                                                 shape=self.body.elem_hess.shape)
                    self._blocks = self.body.compute_corotated_rest_hessians(self._rotations, out=buffer)
                return ElementBlocks(self._blocks, self.scale)
        return Assembled(self.scale * self._assembled_data())
