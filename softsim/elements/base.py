"""`Element`: the finite element of a body, with the kernels that compute on it.

An element object holds what one element type knows about a mesh: its geometry (shape-function
gradients, volumes, quadrature), its masses, and the Taichi kernels of the energy, gradient and
Hessian of a material model (compiled once per model and element type, cached by module), the
element and node rotations, and (where the type has them) matrix-free Hessian products. It
computes at the body's displacements on the device, ``u``, which the body keeps current
(:meth:`upload`); the body keeps the state, the element does the arithmetic.

Per-element results (energies, (3k)-vectors of gradients, (3k)×(3k) Hessians for k-node
elements) are written to buffers and gathered per vertex dof in a fixed order, so results are
bit-for-bit reproducible whatever the number of threads (no floating-point atomics).

Concrete elements: :class:`~softsim.elements.linear.LinearTet` (4 nodes) and
:class:`~softsim.elements.quadratic.QuadraticTet` (10 nodes). What only some have is said by
``has_products`` (matrix-free products, :mod:`softsim.elements.products`) and
``has_rotation_kernels`` (per-element rotations kept on the device); the others raise
``NotImplementedError`` naming the alternative.
"""
import numpy as np
import taichi as ti

from ..material import get_model


class Element:
    """Base of the element types (see the module docstring).

    Parameters
    ----------
    mesh : TetMesh
        Rest configuration, m; ``mesh.tets`` has :attr:`nodes` columns.
    model_name : str
        Material model (:mod:`softsim.material`) of every element.
    u : Taichi ndarray (3 n,)
        The body's displacements on the device, m, flat (dof = 3 v + axis; kept current by the body).
    mu, lam : (m,) float arrays
        Lamé parameters per element, Pa.
    density : (m,) float array
        Mass density per element, kg/m³.

    Attributes
    ----------
    order, nodes : int
        Polynomial order and nodes per element.
    rest_volumes : (m,) ndarray
        Element rest volumes, m³.
    tets : Taichi ndarray
        Element nodes, int32.
    geometry : tuple of Taichi ndarrays
        What the model kernels take after ``(u, tets)``.
    gradients : (m, k, 3) ndarray
        A gradient scale per element node, 1/m, float64 (the shape-function gradients of a linear
        tet; the root-mean-square over the quadrature points of a quadratic one).
    kernels : dict
        The model's compiled kernels (a cached dict shared by elements of the same type and model).
    """

    order = 0
    nodes = 0
    has_products = False
    has_rotation_kernels = False
    #: whether the type takes a ``quadrature_degree`` (a rule for a varying F)
    takes_quadrature_degree = False
    #: whether a model that represents inversion still needs det F to see non-finite deformation
    checks_finiteness = True
    #: where det F is taken, for error messages
    determinant_site = ""

    def __init__(self, mesh, model_name, u, mu, lam, density):
        self.mesh = mesh
        self.model_name = model_name
        self.model = get_model(model_name)
        self.n_vertices, self.n_tets = mesh.n_vertices, mesh.n_tets
        self.block = 3 * self.nodes                       # local dofs of one element (12 or 30)
        self.u = u
        self.dtype = np.float64 if u.dtype == ti.f64 else np.float32
        self.shear_moduli, self.lame_lambdas = np.asarray(mu, float), np.asarray(lam, float)
        self.density = np.asarray(density, float)
        fp, m = u.dtype, mesh.n_tets
        self.mu = ti.ndarray(fp, shape=m)
        self.lam = ti.ndarray(fp, shape=m)
        self.mu.from_numpy(self.shear_moduli.astype(self.dtype))
        self.lam.from_numpy(self.lame_lambdas.astype(self.dtype))
        self.elem_energy = ti.ndarray(fp, shape=m)
        self.elem_det = ti.ndarray(fp, shape=m)
        self.elem_grad = ti.ndarray(fp, shape=m * self.block)
        self.elem_hess = ti.ndarray(fp, shape=m * self.block ** 2)
        self.version = 0                                  # counts uploads of u
        self._host, self._gather_arrays, self._rest_hess = {}, None, None
        # Fixed-order gather of element gradients into vertex dofs.
        local = np.arange(m * self.block)
        dof = (3 * mesh.tets[:, :, None] + np.arange(3)).reshape(-1)
        order = np.argsort(dof, kind="stable")
        self._grad_src = local[order]
        self._grad_ptr = np.searchsorted(dof[order], np.arange(3 * mesh.n_vertices + 1))

    def upload(self, displacements):
        """Copy displacements (n, 3) (C-contiguous, in the kernels' dtype) into ``u``."""
        self.u.from_numpy(displacements.reshape(-1))
        self.version += 1

    # ------------------------------------------------------------------ masses (kg)
    def lumped_masses(self) -> np.ndarray:
        """Lumped node masses, (n,) kg."""
        raise NotImplementedError

    def body_force_masses(self) -> np.ndarray:
        """Consistent nodal weights ∫ ρ N_a dV of a uniform body force, (n,) kg."""
        raise NotImplementedError

    def element_mass_matrices(self) -> np.ndarray:
        """Consistent element mass matrices ∫ ρ N_a N_b dV, (m, k, k) kg."""
        raise NotImplementedError

    # ------------------------------------------------------------------ energy, gradient, Hessian
    def energies(self) -> np.ndarray:
        """Elastic energy of each element, (m,) J."""
        self.kernels["energy"](self.u, self.tets, *self.geometry, self.mu, self.lam, self.elem_energy)
        return self.elem_energy.to_numpy().astype(np.float64)

    def gradient(self) -> np.ndarray:
        """∂E/∂x, (n, 3) N."""
        self.kernels["gradient"](self.u, self.tets, *self.geometry, self.mu, self.lam, self.elem_grad)
        return self.gather_gradient(self.elem_grad)

    def energy_and_gradient(self):
        """Energy (J) and ∂E/∂x ((n, 3) N), from one fused kernel pass where the type has one (the
        same arithmetic and fixed-order sums as :meth:`energies` and :meth:`gradient`)."""
        fused = self.kernels.get("energy_gradient")
        if fused is None:
            return float(np.sum(self.energies())), self.gradient()
        out_e, out_g = self.host_buffers("elastic")
        fused(self.u, self.tets, *self.geometry, self.mu, self.lam, out_e, out_g)   # written in place
        return float(np.sum(out_e.astype(np.float64, copy=False))), self.gather_gradient(out_g)

    def compute_hessians(self):
        """Fill ``elem_hess`` with each element's (3k)×(3k) ∂²E/∂x² (local dof 3 a + axis)."""
        self.kernels["hessian"](self.u, self.tets, *self.geometry, self.mu, self.lam, self.elem_hess)

    def hessians_array(self) -> np.ndarray:
        """The element Hessians last computed, (m, 3k, 3k) float64."""
        k = self.block
        return self.elem_hess.to_numpy().astype(np.float64).reshape(self.n_tets, k, k)

    def projected_hessians(self, positions, displacements):
        """The element Hessians last computed with each indefinite one projected to the nearest
        SPD matrix (negative eigenvalues clamped to zero), and how many were decomposed.

        A model with ``has_analytic_eigensystem`` tells which elements are indefinite in closed
        form from F at the element's points (an element is decomposed when ∂P/∂F is indefinite at
        one of them: positive weights make a pointwise PSD element PSD); otherwise every element is.
        """
        H = self.hessians_array()
        if self.model.has_analytic_eigensystem:
            F = self.point_deformation_gradients(positions, displacements)
            q = F.shape[1]
            mu, lam = self.shear_moduli, self.lame_lambdas
            if q > 1:
                mu, lam = np.repeat(mu, q), np.repeat(lam, q)
            suspect = self.model.indefinite_elements(F.reshape(-1, 3, 3), mu, lam).reshape(-1, q).any(axis=1)
        else:
            suspect = np.ones(self.n_tets, dtype=bool)
        idx = np.flatnonzero(suspect)
        if len(idx):
            w, V = np.linalg.eigh(H[idx])
            H[idx] = np.einsum("eij,ej,ekj->eik", V, np.maximum(w, 0.0), V)
        return H, len(idx)

    def determinants(self) -> np.ndarray:
        """det F of every element (the smallest over its points where F varies), (m,)."""
        self.kernels["det"](self.u, self.tets, self.geometry[0], self.elem_det)
        return self.elem_det.to_numpy().astype(np.float64)

    def deformation_gradients(self, positions, displacements) -> np.ndarray:
        """F of every element (its volume average where F varies), (m, 3, 3), NumPy float64."""
        raise NotImplementedError

    def point_deformation_gradients(self, positions, displacements) -> np.ndarray:
        """F at every point of every element, (m, q, 3, 3) (q = 1 where F is constant)."""
        raise NotImplementedError

    def quadrature_deformation_gradients(self, displacements) -> np.ndarray:
        raise ValueError("quadrature_deformation_gradients is defined for quadratic (order 2) bodies; "
                         "a linear element has one F (deformation_gradients)")

    # ------------------------------------------------------------------ rest and corotated stiffness
    def rest_hessians(self):
        """Each element's Hessian at the rest state (linear elasticity, PSD) in a Taichi ndarray laid
        out as ``elem_hess``, computed once."""
        if self._rest_hess is None:
            zero = ti.ndarray(self.u.dtype, shape=3 * self.n_vertices)
            zero.fill(0)
            self._rest_hess = ti.ndarray(self.elem_hess.dtype, shape=self.n_tets * self.block ** 2)
            self.kernels["hessian"](zero, self.tets, *self.geometry, self.mu, self.lam, self._rest_hess)
            self._corot_hess = ti.ndarray(self.elem_hess.dtype, shape=self.n_tets * self.block ** 2)
        return self._rest_hess

    def corotated_rest_hessians(self, rotations=None, out=None):
        """Q K⁰_e Qᵀ per element (Q = diag(R, ..., R), R the polar rotation of the element's F, or of
        ``rotations`` where given: :meth:`element_rotations`), in ``out`` or a buffer of the element
        laid out as ``elem_hess`` (overwritten by the next call)."""
        rest = self.rest_hessians()
        out = self._corot_hess if out is None else out
        if rotations is not None:
            self._corotate_with(rotations, rest, out)
        else:
            self.kernels["corotate"](self.u, self.tets, *self.corotation_geometry, rest, out)
        return out

    def _corotate_with(self, rotations, rest, out):
        raise NotImplementedError("element rotations are computed for linear tets; quadratic bodies use "
                                  "compute_corotated_rest_hessians()")

    def element_rotations(self, out=None):
        """The polar rotation of every element's F, a Taichi (m, 3, 3) ndarray (``out`` if given)."""
        raise NotImplementedError("element rotations are computed for linear tets; quadratic bodies use "
                                  "compute_corotated_rest_hessians()")

    def node_rotations(self, positions, displacements) -> np.ndarray:
        """A rotation per node, (n, 3, 3): the polar rotation of the volume-weighted mean F of the
        node's elements (the identity where that F is near singular)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ matrix-free products
    def _no_products(self, what="matrix-free Hessian products"):
        return NotImplementedError(f"{what} are computed for linear tets")

    def stiffness(self):
        """Per-element stiffnesses C_e = V_e ∂P/∂F(F_e) (:mod:`softsim.elements.products`)."""
        raise self._no_products()

    def stiffness_buffer(self):
        raise self._no_products()

    def rotated_rest_stiffness(self, rotations, out=None):
        raise self._no_products("matrix-free rest-stiffness products")

    def stiffness_sum(self, elastic_scale, other_scale, other, out):
        raise self._no_products("matrix-free stiffnesses")

    def combine_stiffness(self, a, first, b, second, out):
        raise self._no_products()

    def stress_product(self, v, stiffness):
        raise self._no_products()

    def rest_product(self, reference, rotations, scale=1.0):
        raise self._no_products("matrix-free rest-stiffness products")

    # ------------------------------------------------------------------ gathers, buffers
    def host_buffers(self, name):
        """Preallocated host arrays (m,) and (m·3k,) that kernels write element energies and
        gradients into directly (no device buffer, no copy), one pair per use."""
        if name not in self._host:
            self._host[name] = (np.zeros(self.n_tets, dtype=self.dtype),
                                np.zeros(self.n_tets * self.block, dtype=self.dtype))
        return self._host[name]

    def gather_gradient(self, elem_grad) -> np.ndarray:
        """Sum per-element (3k)-vectors laid out as ``elem_grad`` (a Taichi ndarray or a host
        array) into the vertex dofs, (n, 3), in the fixed order of the mesh (bit-reproducible)."""
        if self.n_tets == 0:
            return np.zeros((self.n_vertices, 3))
        from .products import gather
        src, ptr = self.gather_order()
        out = np.empty(3 * self.n_vertices)
        gather(elem_grad, src, ptr, out)   # a Taichi kernel: each dof's sum in the fixed order
        return out.reshape(self.n_vertices, 3)

    def gather_order(self):
        """(src, ptr) int32: dof d sums element slots src[ptr[d]:ptr[d + 1]] in that order."""
        if self._gather_arrays is None:   # Taichi ndarrays: cheaper kernel arguments than host arrays
            order = []
            for values in (self._grad_src, self._grad_ptr):
                nd = ti.ndarray(ti.i32, shape=len(values))
                nd.from_numpy(np.ascontiguousarray(values, dtype=np.int32))
                order.append(nd)
            self._gather_arrays = tuple(order)
        return self._gather_arrays

    def roundoff_force(self) -> float:
        """Round-off floor of the elastic force residual, N.

        The elastic force at a vertex is a sum of element terms V_e P_e B_e, and the stress P is
        itself a difference of terms of size μ + λ' (λ' = λ + μ) that cancel at small strain, so
        round-off leaves ε V_e (μ_e + λ'_e) |B_e,a| per element and vertex. The floor is
        ε ‖Σ_e V_e (μ_e + λ'_e) |B_e,a|‖ over the vertices a (ε machine epsilon of the kernels'
        dtype): measured residuals of converged solves stall at 0.2-0.3 of it.
        """
        B = self.gradients                                                        # (m, k, 3), 1/m
        weight = self.rest_volumes * (2.0 * self.shear_moduli + self.lame_lambdas)  # V (μ + λ'), N·m
        per_vertex = np.bincount(self.mesh.tets.ravel(), (weight[:, None] * np.linalg.norm(B, axis=2)).ravel(),
                                 minlength=self.n_vertices)
        return float(np.finfo(self.dtype).eps * np.linalg.norm(per_vertex))
