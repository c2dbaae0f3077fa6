"""The linear (4-node) tetrahedron: constant F per element, one-point exact integration.

Geometry: B_e = the shape-function gradients (rows 1..3 of Dm⁻¹ for vertices 1..3, minus their
sum for vertex 0; Dm the edge matrix), F_e = I + Σ_a u_a ⊗ B_a. Kernels see displacements
u = x − X, not positions: F keeps its relative precision in float32 too. Masses: ρV/4 per vertex
(lumped; also the body-force weights), ρV/20 (1 + δ_ab) consistent. Kernels:
:mod:`softsim.elements.linear_kernels` (energy, gradient, Hessian, rotations) and
:mod:`softsim.elements.products` (matrix-free products).
"""
import numpy as np
import taichi as ti

from . import products
from .base import Element
from .kinematics import deformation_gradient  # noqa: F401  (the linear tet's F: imported from here before)
from .linear_kernels import ROTATION_KERNELS, kernels_for


class LinearTet(Element):
    """The linear tetrahedron of a mesh (see the module docstring and :class:`Element`)."""

    order, nodes = 1, 4
    has_products = True
    has_rotation_kernels = True
    checks_finiteness = False   # finite positions give a finite F

    def __init__(self, mesh, model_name, u, mu, lam, density):
        super().__init__(mesh, model_name, u, mu, lam, density)
        m, fp = mesh.n_tets, u.dtype
        self.rest_volumes = mesh.volumes()
        X = mesh.vertices[mesh.tets]
        Dm = np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1))  # columns are edge vectors
        Dm_inv = np.linalg.inv(Dm)
        # B[e, a, j] = ∂F_ij/∂x_{a,i}: rows 1..3 of Dm⁻¹ for vertices 1..3, minus their sum for vertex 0.
        B = np.concatenate([-Dm_inv.sum(axis=1, keepdims=True), Dm_inv], axis=1)
        self.gradients = B.astype(self.dtype).astype(np.float64)          # (m, 4, 3), as the kernels see it
        # Taichi ndarrays (not fields): kernels compile once per dtype, not once per body; flat
        # (softsim.elements.kinematics): copied in by the copy kernel the volumes use already
        self.tets = ti.ndarray(ti.i32, shape=4 * m)
        self.B = ti.ndarray(fp, shape=12 * m)
        self.vol = ti.ndarray(fp, shape=m)
        self.tets.from_numpy(mesh.tets.astype(np.int32).ravel())
        self.B.from_numpy(B.astype(self.dtype).ravel())
        self.vol.from_numpy(self.rest_volumes.astype(self.dtype))
        self.geometry = (self.B, self.vol)       # what the kernels take after (u, tets)
        self.corotation_geometry = (self.B,)
        self.kernels = kernels_for(model_name)
        self._node_pairs = self._product_state = None

    # ------------------------------------------------------------------ masses
    def lumped_masses(self):
        return np.bincount(self.mesh.tets.ravel(), np.repeat(self.density * self.rest_volumes / 4.0, 4),
                           minlength=self.n_vertices)

    def body_force_masses(self):
        return self.lumped_masses()

    def element_mass_matrices(self):
        return (self.density * self.rest_volumes / 20.0)[:, None, None] * (np.ones((4, 4)) + np.eye(4))

    # ------------------------------------------------------------------ deformation
    def deformation_gradients(self, positions, displacements):
        x = positions[self.mesh.tets]
        return np.einsum("eai,eaj->eij", x, self.gradients)

    def point_deformation_gradients(self, positions, displacements):
        return self.deformation_gradients(positions, displacements)[:, None]

    # ------------------------------------------------------------------ rotations
    def element_rotations(self, out=None):
        if out is None:
            out = ti.Matrix.ndarray(3, 3, self.u.dtype, shape=self.n_tets)
        ROTATION_KERNELS["rotations"](self.u, self.tets, self.B, out)
        return out

    def _corotate_with(self, rotations, rest, out):
        ROTATION_KERNELS["corotate_with"](self.tets, rotations, rest, out)

    def node_rotations(self, positions, displacements):
        if self._node_pairs is None:
            self._node_pairs = self.node_gradient_operator()
            self._node_rotations = np.zeros((self.n_vertices, 3, 3), dtype=self.dtype)
        ptr, cols, weights = self._node_pairs
        ROTATION_KERNELS["nodal"](self.u, ptr, cols, weights, self._node_rotations)
        return self._node_rotations.astype(np.float64)

    def node_gradient_operator(self):
        """F_v as a sparse linear function of the displacements: F_v = I + Σ_w u_w ⊗ G_vw with
        G_vw = Σ_(e ∋ v, w) V_e B_e,w / Σ_(e ∋ v) V_e over the node pairs of the elements (the
        volume-weighted mean of F_e = I + Σ_b u_b ⊗ B_e,b, regrouped by node): CSR (ptr,
        neighbour nodes, G (pairs, 3)), built once."""
        tets, n = self.mesh.tets, self.n_vertices
        k = tets.shape[1]
        B = self.gradients                                               # (m, 4, 3)
        V = self.rest_volumes
        rows = np.repeat(tets, k, axis=1).ravel()                        # v of every (e, a, b)
        cols = np.tile(tets, (1, k)).ravel()                             # w
        contrib = (V[:, None, None, None] * np.broadcast_to(B[:, None, :, :], (len(tets), k, k, 3))).reshape(-1, 3)
        key = rows.astype(np.int64) * n + cols
        unique, inverse = np.unique(key, return_inverse=True)
        G = np.zeros((len(unique), 3))
        np.add.at(G, inverse, contrib)
        weight = np.bincount(tets.ravel(), np.repeat(V, k), minlength=n)
        pair_rows = unique // n
        G /= np.maximum(weight, 1e-300)[pair_rows, None]
        ptr = np.searchsorted(pair_rows, np.arange(n + 1)).astype(np.int32)
        return ptr, (unique % n).astype(np.int32), np.ascontiguousarray(G, dtype=self.dtype)

    # ------------------------------------------------------------------ matrix-free products
    def _products(self):
        """Kernels and buffers of the matrix-free products, made on first use."""
        if self._product_state is None:
            self._product_state = dict(
                kernels=products.kernels_for(self.model_name), held=None,
                C=ti.ndarray(self.u.dtype, shape=self.n_tets * products.PACKED),
                elem=ti.ndarray(self.u.dtype, shape=self.n_tets * 12), sum=None)
        return self._product_state

    def stiffness_buffer(self):
        """A new Taichi ndarray for per-element stiffnesses C of :mod:`softsim.elements.products`."""
        return ti.ndarray(self.u.dtype, shape=self.n_tets * products.PACKED)

    def sum_buffer(self):
        """The element's scratch buffer for a sum of stiffnesses C (overwritten by each sum)."""
        state = self._products()
        if state["sum"] is None:
            state["sum"] = self.stiffness_buffer()
        return state["sum"]

    def stiffness(self):
        """C_e = V_e ∂P/∂F(F_e) of every element at the current displacements (the packed symmetric
        9×9 of :mod:`softsim.elements.products`: K_e = Bᵀ C_e B is the element Hessian), in a
        buffer of the element, computed once per upload."""
        state = self._products()
        if state["held"] != self.version:
            state["kernels"]["stress_derivatives"](self.u, self.tets, self.B, self.vol, self.mu, self.lam, state["C"])
            state["held"] = self.version
        return state["C"]

    def rotated_rest_stiffness(self, rotations, out=None):
        """C_e of the corotated rest stiffness Q_e K⁰_e Q_eᵀ (``rotations`` from
        :meth:`element_rotations`), packed as :meth:`stiffness`, in ``out`` (default a new buffer)."""
        out = self.stiffness_buffer() if out is None else out
        self._products()["kernels"]["rotated_rest"](self.tets, self.vol, self.mu, self.lam, rotations, out)
        return out

    def stiffness_sum(self, elastic_scale, other_scale, other, out):
        """out = a C + b C_other in one pass over the elements: a times :meth:`stiffness` (not
        stored on its own) plus b times the per-element stiffnesses ``other``; returns out."""
        self._products()["kernels"]["stiffness_sum"](self.u, self.tets, self.B, self.vol, self.mu, self.lam,
                                                      float(elastic_scale), other, float(other_scale), out)
        return out

    def combine_stiffness(self, a, first, b, second, out):
        """out = a · first + b · second of per-element stiffnesses C (``out`` may be ``first``)."""
        products.combine(float(a), first, float(b), second, out)
        return out

    def stress_product(self, v, stiffness) -> np.ndarray:
        """K v, (3n,) N for v (3n,) m, with K = Σ_e B_eᵀ C_e B_e of per-element stiffnesses
        ``stiffness``: one kernel and a fixed-order gather, no matrix formed."""
        state = self._products()
        src, ptr = self.gather_order()
        out = np.empty(3 * self.n_vertices)
        products.stress_product(np.ascontiguousarray(v, dtype=self.dtype), self.tets, self.B, stiffness,
                                state["elem"], src, ptr, out)
        return out

    def rest_product(self, reference, rotations, scale=1.0):
        """½ s dᵀ K d (J) and s K d ((3n,) N), d = u − u_ref, for the corotated rest stiffness
        K = Σ_e Q_e K⁰_e Q_eᵀ (R_e from ``rotations``), matrix-free: one kernel over the elements
        (K⁰_e = V Bᵀ D⁰ B applied through D⁰ = ∂P/∂F at F = I, never formed) and the fixed-order
        gather. ``reference``: displacements u_ref on the device (a flat (3 n,) Taichi ndarray)."""
        out_e, out_g = self.host_buffers("rotated")
        self.kernels["rest_product"](self.u, reference, self.tets, self.B, self.vol, self.mu, self.lam, rotations,
                                     float(scale), out_e, out_g)
        return float(np.sum(out_e.astype(np.float64, copy=False))), self.gather_gradient(out_g).ravel()
