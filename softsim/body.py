"""`SoftBody`: the state of a deformable body in Taichi fields, and its elastic energy,
forces and stiffness computed by Taichi kernels.

Degrees of freedom are vertex positions in metres, flattened as ``dof = 3 * vertex + axis``.
Linear (4-node) tetrahedra are computed here; quadratic (10-node) ones by the kernels of
:mod:`softsim.elements.quadratic`, through the same methods (``SoftBody(mesh, material, order=2)``).
Per-element results (energies, 12-vectors of gradients, 12×12 Hessians; 30 and 30×30 for
quadratic elements) are written to fields
and gathered per vertex / per matrix entry in a fixed order, so results are bit-for-bit
reproducible whatever the number of threads (no floating-point atomics).
"""

import numpy as np
import taichi as ti

from .backend import ensure_initialized, settings
from .elements import quadratic
from .elements.linear import deformation_gradient
from .errors import InvertedElementError, MeshError
from .material import Material, get_model
from .material.tensor import polar_rotation
from .mesh.tetmesh import TetMesh


def _per_region(material, regions: np.ndarray) -> dict:
    if isinstance(material, Material):
        return {int(r): material for r in np.unique(regions)}
    table = {int(k): v for k, v in dict(material).items()}
    missing = sorted(set(np.unique(regions).tolist()) - set(table))
    if missing:
        raise ValueError(f"no material given for region label(s) {missing}; materials cover {sorted(table)}")
    return table


def _element_order(mesh, order) -> int:
    """The element order of ``mesh`` (1: 4-node tets, 2: 10-node), checked against ``order``."""
    nodes = mesh.tets.shape[1] if mesh.tets.ndim == 2 else None
    inferred = {4: 1, quadratic.NODES: 2}.get(nodes)
    if inferred is None:
        raise MeshError(f"tets must have 4 (linear) or 10 (quadratic) nodes per element, got shape {mesh.tets.shape}")
    declared = getattr(mesh, "order", inferred)
    if declared != inferred:
        raise MeshError(f"mesh.order is {declared} but its tets have {nodes} nodes")
    if order is None:
        return inferred
    if order not in (1, 2):
        raise ValueError(f"order must be 1 (linear tets) or 2 (quadratic tets), got {order!r}")
    if order != inferred:
        hint = ("; make one with softsim.mesh.to_quadratic(mesh)" if order == 2 else
                "; use the corner tets mesh.tets[:, :4] of a linear mesh")
        raise ValueError(f"order={order} asked, but the mesh has {nodes}-node (order {inferred}) tetrahedra{hint}")
    return order


class SoftBody:
    """A tetrahedral FEM body.

    Parameters
    ----------
    mesh : TetMesh
        Rest configuration (metres).
    material : Material or dict[int, Material]
        One material, or one per region label of the mesh. All must use the same model
        (parameters may differ per region).
    order : {1, 2}, optional
        Element order: 1 for linear (4-node) tets, 2 for quadratic (10-node) tets
        (:mod:`softsim.elements.quadratic`). Inferred from ``mesh.tets.shape[1]``; an order that
        disagrees with the mesh is a ``ValueError``.
    quadrature_degree : int, optional
        Quadratic elements only: degree of the quadrature rule of energy, forces and stiffness
        (default 2: the 4-point rule, exact for linear elasticity; see
        :func:`softsim.elements.quadratic.quadrature_rule`).

    Attributes
    ----------
    mesh : TetMesh
    order : int
        1 or 2.
    n_vertices, n_tets, n_dofs : int
        Nodes (for quadratic meshes: corners and mid-edge nodes), elements, 3 × nodes.
    masses : (n,) ndarray
        Lumped node masses in kg: linear, each tet gives ρV/4 to each of its vertices;
        quadratic, HRZ lumping (ρV/36 per corner, 4ρV/27 per mid-edge node of a straight tet).
    body_force_masses : (n,) ndarray
        Consistent nodal weights ∫ ρ N_a dV of a uniform body force (gravity), kg: the lumped
        masses for linear tets; for quadratic ones −ρV/20 per corner and ρV/5 per mid-edge node.
    rest_volumes : (m,) ndarray
        Element rest volumes in m³.
    """

    def __init__(self, mesh: TetMesh, material, order: int | None = None, quadrature_degree: int | None = None):
        ensure_initialized()
        self.mesh = mesh
        self.order = _element_order(mesh, order)
        if quadrature_degree is not None and self.order == 1:
            raise ValueError("quadrature_degree applies to quadratic (order 2) elements; a linear tet has a "
                             "constant F and is integrated exactly at one point")
        self.materials = _per_region(material, mesh.regions)
        models = {mat.model for mat in self.materials.values()}
        if len(models) != 1:
            raise ValueError(f"all regions of one body must share a material model, got {sorted(models)}")
        self.model_name = models.pop()
        self.model = get_model(self.model_name)
        # declared capabilities (softsim.material.registry), never the model's name
        self.allows_inversion = self.model.supports_inversion

        n, m = mesh.n_vertices, mesh.n_tets
        self.n_vertices, self.n_tets, self.n_dofs = n, m, 3 * n
        self.nodes_per_element = mesh.tets.shape[1]
        self._block = 3 * self.nodes_per_element          # local dofs of one element (12 or 30)
        mu = np.array([self.materials[int(r)].shear_modulus for r in mesh.regions])
        lam = np.array([self.materials[int(r)].lame_lambda for r in mesh.regions])
        rho = np.array([self.materials[int(r)].density for r in mesh.regions])
        self._rho = rho
        fp = ti.f64 if settings()["precision"] == "float64" else ti.f32
        self.dtype = np.float64 if fp == ti.f64 else np.float32
        if self.order == 2:
            self._init_quadratic(mesh, rho, fp, quadratic.DEFAULT_QUADRATURE_DEGREE if quadrature_degree is None
                                 else quadrature_degree)
        else:
            self._init_linear(mesh, rho, fp)
        self.mu = ti.ndarray(fp, shape=m)
        self.lam = ti.ndarray(fp, shape=m)
        self.elem_energy = ti.ndarray(fp, shape=m)
        self.elem_det = ti.ndarray(fp, shape=m)
        self.elem_grad = ti.ndarray(fp, shape=m * self._block)
        self.elem_hess = ti.ndarray(fp, shape=m * self._block ** 2)
        self._mu, self._lam = mu, lam
        self.mu.from_numpy(mu.astype(self.dtype))
        self.lam.from_numpy(lam.astype(self.dtype))
        self._positions = mesh.vertices.copy()
        self._displacements = np.zeros((n, 3))
        self._uploaded = np.zeros((n, 3), dtype=self.dtype)   # what the kernels' u holds
        self.u.from_numpy(self._uploaded)

        # Fixed-order gather of element gradients into vertex dofs.
        local = np.arange(m * self._block)
        dof = (3 * mesh.tets[:, :, None] + np.arange(3)).reshape(-1)
        order = np.argsort(dof, kind="stable")
        self._grad_src = local[order]
        self._grad_ptr = np.searchsorted(dof[order], np.arange(3 * n + 1))

    def _init_linear(self, mesh, rho, fp):
        n, m = mesh.n_vertices, mesh.n_tets
        self.rest_volumes = mesh.volumes()
        self.masses = np.bincount(mesh.tets.ravel(), np.repeat(rho * self.rest_volumes / 4.0, 4), minlength=n)
        self.body_force_masses = self.masses
        X = mesh.vertices[mesh.tets]
        Dm = np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1))  # columns are edge vectors
        Dm_inv = np.linalg.inv(Dm)
        # B[e, a, j] = ∂F_ij/∂x_{a,i}: rows 1..3 of Dm⁻¹ for vertices 1..3, minus their sum for vertex 0.
        B = np.concatenate([-Dm_inv.sum(axis=1, keepdims=True), Dm_inv], axis=1)
        # Taichi ndarrays (not fields): kernels compile once per dtype, not once per body.
        # Kernels see displacements u = x − X, not positions: F = I + Σ_a u_a ⊗ B_a keeps its
        # relative precision in float32 too (absolute positions would lose it to the offset).
        self.u = ti.Vector.ndarray(3, fp, shape=n)
        self.tets = ti.Vector.ndarray(4, ti.i32, shape=m)
        self.B = ti.Matrix.ndarray(4, 3, fp, shape=m)
        self.vol = ti.ndarray(fp, shape=m)
        self.tets.from_numpy(mesh.tets.astype(np.int32))
        self.B.from_numpy(B.astype(self.dtype))
        self.vol.from_numpy(self.rest_volumes.astype(self.dtype))
        self._geometry = (self.B, self.vol)       # what the kernels take after (u, tets)
        self._corotation_geometry = (self.B,)
        self._kernels = _kernels_for(self.model_name)

    def _init_quadratic(self, mesh, rho, fp, quadrature_degree):
        """Quadratic (10-node) elements (:mod:`softsim.elements.quadratic`): shape-function
        gradients and weights at the quadrature points, HRZ-lumped masses, consistent body-force
        weights."""
        n, m = mesh.n_vertices, mesh.n_tets
        X = mesh.vertices[mesh.tets]                                  # (m, 10, 3)
        self.quadrature_degree = int(quadrature_degree)
        bary, w = quadratic.quadrature_rule(self.quadrature_degree)
        B, W, _ = quadratic.isoparametric_geometry(X, bary, w)       # (m, q, 10, 3), (m, q)
        self.quadrature_points = bary
        self._element_mass = quadratic.element_mass_matrices(X, rho)  # (m, 10, 10) kg
        self.rest_volumes = self._element_mass.sum(axis=(1, 2)) / rho
        self.masses = np.bincount(mesh.tets.ravel(), quadratic.hrz_lumped_masses(self._element_mass).ravel(),
                                  minlength=n)
        self.body_force_masses = np.bincount(mesh.tets.ravel(), quadratic.body_force_weights(X, rho).ravel(),
                                             minlength=n)
        self._Bq = B
        self.u = ti.Vector.ndarray(3, fp, shape=n)
        self.tets = ti.ndarray(ti.i32, shape=(m, quadratic.NODES))
        self.Bq = ti.ndarray(fp, shape=B.shape)
        self.Wq = ti.ndarray(fp, shape=W.shape)
        self.tets.from_numpy(mesh.tets.astype(np.int32))
        self.Bq.from_numpy(B.astype(self.dtype))
        self.Wq.from_numpy(W.astype(self.dtype))
        self._Wq = W
        # B: the root-mean-square shape-function gradient of each node over the quadrature
        # points, (m, 10, 3) 1/m: the gradient scale the solver's round-off floor reads.
        self.B = ti.Matrix.ndarray(quadratic.NODES, 3, fp, shape=m)
        self.B.from_numpy(np.sqrt(np.mean(B ** 2, axis=1)).astype(self.dtype))
        self._geometry = (self.Bq, self.Wq)
        self._corotation_geometry = (self.Bq, self.Wq)
        self._kernels = quadratic.kernels_for(self.model_name)

    def mass_matrix(self, lumped: bool = False):
        """The vertex mass matrix, an (n, n) scipy CSR matrix in kg (the same for each axis:
        the dof matrix is ``kron(M, I₃)``).

        ``lumped=False``: consistent, M_ab = Σ_e ∫ ρ N_a N_b dV (exact; linear: ρV/20 (1 + δ_ab)).
        ``lumped=True``: the diagonal of :attr:`masses` (linear: ρV/4 per vertex; quadratic: HRZ).
        """
        import scipy.sparse as sp
        n = self.n_vertices
        if lumped:
            return sp.diags(self.masses).tocsr()
        tets = self.mesh.tets
        k = self.nodes_per_element
        if self.order == 2:
            Me = self._element_mass
        else:
            Me = (self._rho * self.rest_volumes / 20.0)[:, None, None] * (np.ones((4, 4)) + np.eye(4))
        rows = np.repeat(tets, k, axis=1).ravel()
        cols = np.tile(tets, (1, k)).ravel()
        return sp.csr_matrix((Me.ravel(), (rows, cols)), shape=(n, n))

    # ------------------------------------------------------------------ state
    @property
    def positions(self) -> np.ndarray:
        """Current vertex positions, (n, 3) metres (a copy)."""
        return self._positions.copy()

    @positions.setter
    def positions(self, value):
        value = np.asarray(value, dtype=np.float64).reshape(self.n_vertices, 3)
        if not np.all(np.isfinite(value)):
            raise InvertedElementError("refusing to set non-finite vertex positions")
        self._positions = value.copy()
        self._displacements = self._positions - self.mesh.vertices
        self._upload_displacements()

    @property
    def displacements(self) -> np.ndarray:
        """Current displacements from the rest positions, (n, 3) metres (a copy).

        The kernels work on displacements, and setting them (rather than positions) keeps their
        full precision: a position of magnitude |x| is only resolved to ε|x| (2e-17 m at 0.1 m),
        a displacement u to ε|u|. The Newton solver iterates on displacements so that its
        residual can fall below the force of one position ulp (‖K‖ ε |x|)."""
        return self._displacements.copy()

    @displacements.setter
    def displacements(self, value):
        value = np.asarray(value, dtype=np.float64).reshape(self.n_vertices, 3)
        if not np.all(np.isfinite(value)):
            raise InvertedElementError("refusing to set non-finite vertex displacements")
        self._displacements = value.copy()
        self._positions = self.mesh.vertices + self._displacements
        self._upload_displacements()

    def _upload_displacements(self):
        """Copy the displacements into the kernels' ``u`` unless it holds these bits already (a
        solver sets the same state several times per step; the copy is the costly part)."""
        device = np.ascontiguousarray(self._displacements, dtype=self.dtype)
        last = getattr(self, "_uploaded", None)
        if last is None or not np.array_equal(device.view(np.uint8), last.view(np.uint8)):   # bits, not values
            self.u.from_numpy(device)
            self._uploaded = device.copy()

    @property
    def rest_positions(self) -> np.ndarray:
        return self.mesh.vertices

    # ------------------------------------------------------------------ physics
    def element_energies(self) -> np.ndarray:
        """Elastic energy of each element at the current positions, in J."""
        self._kernels["energy"](self.u, self.tets, *self._geometry, self.mu, self.lam, self.elem_energy)
        return self.elem_energy.to_numpy().astype(np.float64)

    def elastic_energy(self) -> float:
        """Total elastic energy in J (summed in a fixed order)."""
        return float(np.sum(self.element_energies()))

    def elastic_gradient(self) -> np.ndarray:
        """∂E/∂x, (n, 3) in N (the negative of the elastic forces)."""
        self._kernels["gradient"](self.u, self.tets, *self._geometry, self.mu, self.lam, self.elem_grad)
        return self._gather_gradient(self.elem_grad)

    def elastic_energy_and_gradient(self):
        """Elastic energy (J) and ∂E/∂x ((n, 3) N) at the current positions, from one kernel pass
        over the elements for linear tets (F, Ψ and P computed once per element; quadratic
        elements: the energy and gradient kernels). The same values as :meth:`elastic_energy` and
        :meth:`elastic_gradient` (same per-element arithmetic, same fixed-order sums)."""
        fused = self._kernels.get("energy_gradient")
        if fused is None:
            return self.elastic_energy(), self.elastic_gradient()
        out_e, out_g = self._host_buffers("elastic")
        fused(self.u, self.tets, *self._geometry, self.mu, self.lam, out_e, out_g)   # written in place
        return float(np.sum(out_e.astype(np.float64, copy=False))), self._gather_gradient(out_g)

    def _host_buffers(self, name):
        """Preallocated host arrays (m,) and (m·3k,) that kernels write element energies and
        gradients into directly (no device buffer, no copy), one pair per use."""
        buffers = self.__dict__.setdefault("_host", {})
        if name not in buffers:
            buffers[name] = (np.zeros(self.n_tets, dtype=self.dtype), np.zeros(self.n_tets * self._block, dtype=self.dtype))
        return buffers[name]

    def _gather_gradient(self, elem_grad) -> np.ndarray:
        """Sum per-element (3k)-vectors laid out as ``elem_grad`` (a Taichi ndarray or a host
        array) into the vertex dofs, (n, 3), in the fixed order of the mesh (bit-reproducible)."""
        if self.n_tets == 0:
            return np.zeros((self.n_vertices, 3))
        from .elements.products import gather
        src, ptr = self._gather_order()
        out = np.empty(self.n_dofs)
        gather(elem_grad, src, ptr, out)   # a Taichi kernel: each dof's sum in the fixed order
        return out.reshape(self.n_vertices, 3)

    def _gather_order(self):
        """(src, ptr) int32: dof d sums element slots src[ptr[d]:ptr[d + 1]] in that order."""
        order = getattr(self, "_gather_arrays", None)
        if order is None:   # Taichi ndarrays: cheaper kernel arguments than host arrays
            order = []
            for values in (self._grad_src, self._grad_ptr):
                nd = ti.ndarray(ti.i32, shape=len(values))
                nd.from_numpy(np.ascontiguousarray(values, dtype=np.int32))
                order.append(nd)
            order = self._gather_arrays = tuple(order)
        return order

    # ------------------------------------------------------------------ rotations (damping, warping)
    @property
    def has_rotation_kernels(self) -> bool:
        """Whether the per-element rotation kernels (:meth:`compute_element_rotations`,
        :meth:`corotated_rest_product`) exist for this element (linear tets; quadratic elements
        use :meth:`compute_corotated_rest_hessians`)."""
        return self.order == 1

    def compute_element_rotations(self, out=None):
        """The polar rotation R_e of every element's F at the current positions (identity where F
        is near singular, |det F| ≤ 1e-8), left in a Taichi (m, 3, 3) ndarray (``out`` if given,
        else a new one) for :meth:`corotated_rest_product` and
        :meth:`compute_corotated_rest_hessians` (``rotations=``). Linear tets only."""
        if not self.has_rotation_kernels:
            raise NotImplementedError("element rotations are computed for linear tets; quadratic bodies use "
                                      "compute_corotated_rest_hessians()")
        if out is None:
            out = ti.Matrix.ndarray(3, 3, self.u.dtype, shape=self.n_tets)
        _ROTATION_KERNELS["rotations"](self.u, self.tets, self.B, out)
        return out

    def corotated_rest_product(self, reference, rotations, scale=1.0):
        """½ s dᵀ K d (J) and s K d ((n_dofs,) N), d = x − x_ref the displacement from a reference
        configuration, for the corotated rest stiffness K = Σ_e Q_e K⁰_e Q_eᵀ (Q_e = diag(R_e,
        R_e, R_e, R_e), R_e from ``rotations``, a :meth:`compute_element_rotations` result),
        matrix-free at the current positions x: one kernel over the elements (d_e from the
        displacements on the device; K⁰_e = V Bᵀ D⁰ B applied through D⁰ = ∂P/∂F at F = I,
        never formed) and the fixed-order gather of the gradient (bit-reproducible). ``reference``: displacements u_ref = x_ref − X, a Taichi vector
        ndarray of :meth:`device_displacements`; ``scale`` s. Linear tets only."""
        out_e, out_g = self._host_buffers("rotated")
        self._kernels["rest_product"](self.u, reference, self.tets, self.B, self.vol, self.mu, self.lam, rotations,
                                      float(scale), out_e, out_g)
        return float(np.sum(out_e.astype(np.float64, copy=False))), self._gather_gradient(out_g).ravel()

    # ------------------------------------------------------------------ matrix-free products
    @property
    def has_hessian_products(self) -> bool:
        """Whether :meth:`hessian_product` and :meth:`corotated_rest_matvec` exist for this element
        (linear tets; quadratic elements are assembled)."""
        return self.order == 1

    def _products(self):
        """Kernels and buffers of the matrix-free products, made on first use."""
        if getattr(self, "_product_state", None) is None:
            from .elements import products
            self._product_state = dict(
                module=products, kernels=products.kernels_for(self.model_name),
                C=ti.ndarray(self.u.dtype, shape=self.n_tets * products.PACKED), held=None,
                elem=ti.ndarray(self.u.dtype, shape=self.n_tets * 12))
        return self._product_state

    def stiffness_buffer(self):
        """A new Taichi ndarray for per-element stiffnesses C of :mod:`softsim.elements.products`."""
        from .elements.products import PACKED
        return ti.ndarray(self.u.dtype, shape=self.n_tets * PACKED)

    def element_stiffness(self):
        """C_e = V_e ∂P/∂F(F_e) of every element at the current positions (the packed symmetric
        9×9 of :mod:`softsim.elements.products`: K_e = Bᵀ C_e B is the element Hessian), in a
        Taichi ndarray of the body, computed once per state. Linear tets only."""
        if not self.has_hessian_products:
            raise NotImplementedError("matrix-free Hessian products are computed for linear tets")
        state = self._products()
        if state["held"] is not self._uploaded:
            state["kernels"]["stress_derivatives"](self.u, self.tets, self.B, self.vol, self.mu, self.lam, state["C"])
            state["held"] = self._uploaded
        return state["C"]

    def rotated_rest_stiffness(self, rotations, out=None):
        """C_e of the corotated rest stiffness Q_e K⁰_e Q_eᵀ (``rotations`` from
        :meth:`compute_element_rotations`), packed as :meth:`element_stiffness`, in ``out`` (a
        :meth:`stiffness_buffer`; default a new one). Linear tets only."""
        if not self.has_hessian_products:
            raise NotImplementedError("matrix-free rest-stiffness products are computed for linear tets")
        out = self.stiffness_buffer() if out is None else out
        self._products()["kernels"]["rotated_rest"](self.tets, self.vol, self.mu, self.lam, rotations, out)
        return out

    def stiffness_sum(self, elastic_scale, other_scale, other, out):
        """out = a C + b C_other in one pass over the elements: a times :meth:`element_stiffness`
        (at the current positions, not stored on its own) plus b times the per-element
        stiffnesses ``other`` (e.g. :meth:`rotated_rest_stiffness`: an implicit step's
        elasticity plus its Rayleigh damping); returns out. Linear tets only."""
        if not self.has_hessian_products:
            raise NotImplementedError("matrix-free stiffnesses are computed for linear tets")
        self._products()["kernels"]["stiffness_sum"](self.u, self.tets, self.B, self.vol, self.mu, self.lam,
                                                      float(elastic_scale), other, float(other_scale), out)
        return out

    def combine_stiffness(self, a, first, b, second, out):
        """out = a · first + b · second of per-element stiffnesses C (Taichi ndarrays; ``out`` may
        be ``first``); returns out."""
        self._products()["module"].combine(float(a), first, float(b), second, out)
        return out

    def stress_product(self, v, stiffness) -> np.ndarray:
        """K v, (n_dofs,) N for v (n_dofs,) m, with K = Σ_e B_eᵀ C_e B_e of per-element
        stiffnesses ``stiffness`` (:meth:`element_stiffness`, :meth:`rotated_rest_stiffness` or a
        combination): one kernel and a fixed-order gather, no matrix formed."""
        state = self._products()
        src, ptr = self._gather_order()
        out = np.empty(self.n_dofs)
        state["module"].stress_product(np.ascontiguousarray(v, dtype=self.dtype), self.tets, self.B, stiffness,
                                       state["elem"], src, ptr, out)
        return out

    def hessian_product(self, v) -> np.ndarray:
        """(∂²E/∂x²) v at the current positions, (n_dofs,) N for v (n_dofs,) m, matrix-free: the
        matrix :meth:`compute_element_hessians` assembles (unprojected). Linear tets only."""
        return self.stress_product(v, self.element_stiffness())

    def corotated_rest_matvec(self, v, rotations, scale=1.0) -> np.ndarray:
        """s K v, (n_dofs,) N for v (n_dofs,) m, K = Σ_e Q_e K⁰_e Q_eᵀ the corotated rest stiffness
        of :meth:`corotated_rest_product`, matrix-free. Linear tets only."""
        return float(scale) * self.stress_product(v, self.rotated_rest_stiffness(rotations))

    def device_displacements(self, displacements, out=None):
        """Displacements (n, 3) m in a Taichi vector ndarray (``out`` if given, overwritten), e.g.
        the reference state of :meth:`corotated_rest_product`."""
        if out is None:
            out = ti.Vector.ndarray(3, self.u.dtype, shape=self.n_vertices)
        out.from_numpy(np.ascontiguousarray(displacements, dtype=self.dtype).reshape(self.n_vertices, 3))
        return out

    def compute_element_hessians(self):
        """Fill ``elem_hess`` with each element's 12×12 (quadratic: 30×30) ∂²E/∂x² (local dof =
        3 a + axis, a the element's node)."""
        self._kernels["hessian"](self.u, self.tets, *self._geometry, self.mu, self.lam, self.elem_hess)

    def element_hessians(self) -> np.ndarray:
        """Compute the element Hessians and return them as an (m, 12, 12) array ((m, 30, 30) for
        quadratic elements)."""
        self.compute_element_hessians()
        return self.element_hessians_array()

    def _rest_hessians_ndarray(self):
        if getattr(self, "_rest_hess", None) is None:
            zero = ti.Vector.ndarray(3, self.u.dtype, shape=self.n_vertices)
            zero.fill(0)
            self._rest_hess = ti.ndarray(self.elem_hess.dtype, shape=self.n_tets * self._block ** 2)
            self._kernels["hessian"](zero, self.tets, *self._geometry, self.mu, self.lam, self._rest_hess)
            self._corot_hess = ti.ndarray(self.elem_hess.dtype, shape=self.n_tets * self._block ** 2)
        return self._rest_hess

    def rest_element_hessians(self) -> np.ndarray:
        """Each element's 12×12 stiffness at the rest state (linear elasticity; positive
        semi-definite), (m, 12, 12) N/m ((m, 30, 30) quadratic). Leaves the current state and
        ``elem_hess`` untouched."""
        k = self._block
        return self._rest_hessians_ndarray().to_numpy().astype(np.float64).reshape(self.n_tets, k, k)

    def corotated_rest_hessians(self) -> np.ndarray:
        """The rest stiffness of each element turned by its polar rotation R at the current
        positions, Q K⁰ Qᵀ with Q = diag(R, R, R, R) (SOFA's corotational stiffness; positive
        semi-definite like K⁰), (m, 12, 12) N/m. Quadratic elements: one rotation per element,
        the polar rotation of the element's volume-averaged F, Q = diag(R, ..., R) (10 blocks),
        (m, 30, 30)."""
        k = self._block
        return self.compute_corotated_rest_hessians().to_numpy().astype(np.float64).reshape(self.n_tets, k, k)

    def compute_corotated_rest_hessians(self, rotations=None, out=None):
        """As :meth:`corotated_rest_hessians`, left in a Taichi ndarray of m·144 (m·900) values (laid out
        as ``elem_hess``, which stays untouched) for :meth:`StiffnessAssembler.element_data`.
        ``rotations``: element rotations of :meth:`compute_element_rotations` (linear tets), used
        instead of the polar rotations at the current positions (the same values when taken there).
        ``out``: a Taichi ndarray of that layout to write into (default: a buffer of the body,
        overwritten by the next call)."""
        rest = self._rest_hessians_ndarray()
        out = self._corot_hess if out is None else out
        if rotations is not None:
            _ROTATION_KERNELS["corotate_with"](self.tets, rotations, rest, out)
        else:
            self._kernels["corotate"](self.u, self.tets, *self._corotation_geometry, rest, out)
        return out

    def element_hessians_array(self) -> np.ndarray:
        """The element Hessians last computed, as an (m, 12, 12) array ((m, 30, 30) quadratic)."""
        k = self._block
        return self.elem_hess.to_numpy().astype(np.float64).reshape(self.n_tets, k, k)

    def projected_element_hessians(self) -> np.ndarray:
        """The element Hessians last computed, with each indefinite one projected to the nearest
        SPD matrix (negative eigenvalues clamped to zero), as an (m, 12, 12) array ((m, 30, 30)).

        A model that declares ``has_analytic_eigensystem`` (the stable neo-Hookean one) tells
        which elements are indefinite in closed form (its ``indefinite_elements``), and only those
        are eigen-decomposed; for any other model every element is. A quadratic element is
        decomposed when ∂P/∂F is indefinite at one of its quadrature points (positive weights:
        PSD at every point makes the element Hessian PSD).
        """
        H = self.element_hessians_array()
        if self.model.has_analytic_eigensystem and self.order == 2:
            F = self.quadrature_deformation_gradients()
            q = F.shape[1]
            suspect = self.model.indefinite_elements(F.reshape(-1, 3, 3), np.repeat(self._mu, q),
                                                     np.repeat(self._lam, q)).reshape(-1, q).any(axis=1)
        elif self.model.has_analytic_eigensystem:
            suspect = self.model.indefinite_elements(self.deformation_gradients(), self._mu, self._lam)
        else:
            suspect = np.ones(self.n_tets, dtype=bool)
        idx = np.flatnonzero(suspect)
        self.last_projection_count = len(idx)
        if len(idx):
            w, V = np.linalg.eigh(H[idx])
            H[idx] = np.einsum("eij,ej,ekj->eik", V, np.maximum(w, 0.0), V)
        return H

    def nodal_rotations(self) -> np.ndarray:
        """A rotation per node, (n, 3, 3): the polar rotation of the volume-weighted mean
        deformation gradient of the node's elements (F_v = Σ_e∋v V_e F_e / Σ_e∋v V_e; the
        identity where F_v is near singular). The rotation field a warped (corotated)
        factorisation is turned by (:mod:`softsim.solver.linear.reuse`)."""
        if self.order == 1:
            if getattr(self, "_node_pairs", None) is None:
                self._node_pairs = self._node_gradient_operator()
                self._node_rotations = np.zeros((self.n_vertices, 3, 3), dtype=self.dtype)
            ptr, cols, weights = self._node_pairs
            _ROTATION_KERNELS["nodal"](self.u, ptr, cols, weights, self._node_rotations)
            return self._node_rotations.astype(np.float64)
        if getattr(self, "_node_average", None) is None:
            import scipy.sparse as sp
            k = self.nodes_per_element
            rows = self.mesh.tets.ravel()
            cols = np.repeat(np.arange(self.n_tets), k)
            weights = np.repeat(self.rest_volumes, k)
            A = sp.csr_matrix((weights, (rows, cols)), shape=(self.n_vertices, self.n_tets))
            self._node_average = sp.diags(1.0 / np.maximum(np.asarray(A.sum(axis=1)).ravel(), 1e-300)) @ A
        Fv = (self._node_average @ self.deformation_gradients().reshape(self.n_tets, 9)).reshape(-1, 3, 3)
        U, _, Vt = np.linalg.svd(Fv)
        flip = np.linalg.det(U) * np.linalg.det(Vt) < 0
        U[flip, :, 2] *= -1.0
        R = U @ Vt
        singular = ~(np.abs(np.linalg.det(Fv)) > 1e-8)
        R[singular] = np.eye(3)
        return R

    def _node_gradient_operator(self):
        """F_v as a sparse linear function of the displacements (linear tets): F_v = I + Σ_w u_w ⊗
        G_vw with G_vw = Σ_(e ∋ v, w) V_e B_e,w / Σ_(e ∋ v) V_e over the node pairs of the
        elements (the volume-weighted mean of F_e = I + Σ_b u_b ⊗ B_e,b, regrouped by node):
        CSR (ptr, neighbour nodes, G (pairs, 3)), built once."""
        tets = self.mesh.tets
        k = tets.shape[1]
        B = self.B.to_numpy().astype(np.float64)                         # (m, 4, 3)
        V = self.rest_volumes
        rows = np.repeat(tets, k, axis=1).ravel()                        # v of every (e, a, b)
        cols = np.tile(tets, (1, k)).ravel()                             # w
        contrib = (V[:, None, None, None] * np.broadcast_to(B[:, None, :, :], (len(tets), k, k, 3))).reshape(-1, 3)
        key = rows.astype(np.int64) * self.n_vertices + cols
        unique, inverse = np.unique(key, return_inverse=True)
        G = np.zeros((len(unique), 3))
        np.add.at(G, inverse, contrib)
        weight = np.bincount(tets.ravel(), np.repeat(V, k), minlength=self.n_vertices)
        pair_rows = unique // self.n_vertices
        G /= np.maximum(weight, 1e-300)[pair_rows, None]
        ptr = np.searchsorted(pair_rows, np.arange(self.n_vertices + 1)).astype(np.int32)
        return ptr, (unique % self.n_vertices).astype(np.int32), np.ascontiguousarray(G, dtype=self.dtype)

    def deformation_gradients(self) -> np.ndarray:
        """F of every element, (m, 3, 3). Quadratic elements: the volume average of F over the
        element (Σ_q W_q F_q / Σ_q W_q; F varies linearly inside a straight P2 element)."""
        if self.order == 2:
            F = self.quadrature_deformation_gradients()
            return np.einsum("eq,eqij->eij", self._Wq, F) / self._Wq.sum(axis=1)[:, None, None]
        x = self._positions[self.mesh.tets]
        B = self.B.to_numpy()
        return np.einsum("eai,eaj->eij", x, B)

    def quadrature_deformation_gradients(self) -> np.ndarray:
        """Quadratic elements: F at every quadrature point, (m, q, 3, 3) (NumPy, float64)."""
        if self.order != 2:
            raise ValueError("quadrature_deformation_gradients is defined for quadratic (order 2) bodies; "
                             "a linear element has one F (deformation_gradients)")
        u = self._displacements[self.mesh.tets]                      # (m, 10, 3)
        return np.eye(3) + np.einsum("eai,eqaj->eqij", u, self._Bq)

    def element_determinants(self) -> np.ndarray:
        """det F of every element at the current positions (quadratic elements: the smallest
        det F over the element's quadrature points)."""
        self._kernels["det"](self.u, self.tets, self._geometry[0], self.elem_det)
        return self.elem_det.to_numpy().astype(np.float64)

    def check_elements(self, where: str = ""):
        """Raise :class:`InvertedElementError` if an element is inverted (det F ≤ 0) and the
        material cannot represent it, or if any element quantity is not finite. A material that
        represents inversion needs no determinant here: positions are finite (the setters refuse
        others) and a solve checks its energy is finite."""
        if self.allows_inversion and self.order == 1:
            return
        J = self.element_determinants()
        bad = ~np.isfinite(J)
        if bad.any():
            raise InvertedElementError(f"{where}non-finite deformation in element {int(np.flatnonzero(bad)[0])}")
        if not self.allows_inversion and (J <= 0).any():
            e = int(np.argmin(J))
            at = " at a quadrature point" if self.order == 2 else ""
            raise InvertedElementError(
                f"{where}element {e} inverted{at} (det F = {J[e]:.3g}) and the {self.model_name} model cannot "
                "handle inversion; use a model that supports inversion (stable_neo_hookean) or smaller "
                "load steps")


_KERNEL_CACHE: dict = {}




@ti.func
def rotation_of(F):
    """The polar rotation of F; the identity where F is near singular (|det F| <= 1e-8)."""
    R = ti.Matrix.identity(float, 3)
    if ti.abs(F.determinant()) > 1e-8:
        R = polar_rotation(F)
    return R


@ti.func
def turn_rest_block(R, rest: ti.template(), out: ti.template(), e):
    """out_e = Q K⁰_e Qᵀ, Q = diag(R, R, R, R): (a i, b k) entry Σ_jl R_ij K⁰_(a j),(b l) R_kl."""
    for a, b in ti.ndrange(4, 4):
        base = e * 144 + 3 * a * 12 + 3 * b
        for i, k in ti.static(ti.ndrange(3, 3)):
            acc = 0.0
            for j, l in ti.static(ti.ndrange(3, 3)):
                acc += R[i, j] * rest[base + j * 12 + l] * R[k, l]
            out[base + i * 12 + k] = acc


def _kernels_for(model_name: str) -> dict:
    """Compile-once Taichi kernels for a material model."""
    model = get_model(model_name)
    key = (model_name, id(model))  # a name re-registered with another model gets its own kernels
    if key in _KERNEL_CACHE:
        return _KERNEL_CACHE[key]

    arr = ti.types.ndarray()

    @ti.func
    def scatter_gradient(P, Bm, factor, out: ti.template(), e):
        # out_(e, a, i) = factor Σ_j P_ij B[a,j]  (∂E_e/∂x_(a,i) with factor = V)
        for a, i in ti.static(ti.ndrange(4, 3)):
            g = 0.0
            for j in ti.static(range(3)):
                g += P[i, j] * Bm[a, j]
            out[e * 12 + 3 * a + i] = factor * g

    @ti.kernel
    def energy(x: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, out: arr):
        for e in range(tets.shape[0]):
            F = deformation_gradient(x, tets, B, e)
            out[e] = vol[e] * model.energy_density(F, mu[e], lam[e])

    @ti.kernel
    def det(x: arr, tets: arr, B: arr, out: arr):
        for e in range(tets.shape[0]):
            out[e] = deformation_gradient(x, tets, B, e).determinant()

    @ti.kernel
    def gradient(x: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, out: arr):
        # ∂E_e/∂x_(a,i) = V Σ_j P_ij B[a,j]
        for e in range(tets.shape[0]):
            F = deformation_gradient(x, tets, B, e)
            scatter_gradient(model.first_piola(F, mu[e], lam[e]), B[e], vol[e], out, e)

    @ti.kernel
    def hessian(x: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, out: arr):
        # H_(a,i),(b,k) = V Σ_jl B[a,j] ∂P_ij/∂F_kl B[b,l]
        for e in range(tets.shape[0]):
            F = deformation_gradient(x, tets, B, e)
            D = model.stress_derivative(F, mu[e], lam[e])
            Bm = B[e]
            V = vol[e]
            for a, i in ti.static(ti.ndrange(4, 3)):
                G = ti.Matrix.zero(float, 3, 3)  # G[k, l] = Σ_j B[a,j] D[3i+j, 3k+l]
                for k, l in ti.static(ti.ndrange(3, 3)):
                    for j in ti.static(range(3)):
                        G[k, l] += Bm[a, j] * D[3 * i + j, 3 * k + l]
                for b, k in ti.static(ti.ndrange(4, 3)):
                    h = 0.0
                    for l in ti.static(range(3)):
                        h += G[k, l] * Bm[b, l]
                    out[e * 144 + (3 * a + i) * 12 + 3 * b + k] = V * h

    @ti.kernel
    def corotate(x: arr, tets: arr, B: arr, rest: arr, out: arr):
        # out_e = Q K⁰_e Qᵀ, Q = diag(R, R, R, R), R the polar rotation of F (identity if F is
        # near singular): (a i, b k) entry Σ_jl R_ij K⁰_(a j),(b l) R_kl
        for e in range(tets.shape[0]):
            turn_rest_block(rotation_of(deformation_gradient(x, tets, B, e)), rest, out, e)

    @ti.kernel
    def energy_gradient(x: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, out_e: arr, out_g: arr):
        # energy and gradient in one pass (F once per element): the arithmetic of energy and gradient
        for e in range(tets.shape[0]):
            F = deformation_gradient(x, tets, B, e)
            out_e[e] = vol[e] * model.energy_density(F, mu[e], lam[e])
            scatter_gradient(model.first_piola(F, mu[e], lam[e]), B[e], vol[e], out_g, e)

    @ti.kernel
    def rest_product(u: arr, u_ref: arr, tets: arr, B: arr, vol: arr, mu: arr, lam: arr, rot: arr, scale: ti.f64,
                     out_e: arr, out_g: arr):
        # y_e = s Q K⁰_e Qᵀ d_e with K⁰_e = V Bᵀ D⁰ B (D⁰ = ∂P/∂F at F = I, the rest Hessian's
        # arithmetic), applied without forming K⁰: G = Σ_a (Rᵀ d_a) ⊗ B_a, P = D⁰ : G,
        # y_a = V R P B_a; energy ½ s d_eᵀ y_e / s
        for e in range(tets.shape[0]):
            t = tets[e]
            R = rot[e]
            Bm = B[e]
            G = ti.Matrix.zero(float, 3, 3)
            for a in ti.static(range(4)):
                da = R.transpose() @ (u[t[a]] - u_ref[t[a]])
                for i, j in ti.static(ti.ndrange(3, 3)):
                    G[i, j] += da[i] * Bm[a, j]
            D = model.stress_derivative(ti.Matrix.identity(float, 3), mu[e], lam[e])
            P = ti.Matrix.zero(float, 3, 3)
            for i, j in ti.static(ti.ndrange(3, 3)):
                acc = 0.0
                for k, l in ti.static(ti.ndrange(3, 3)):
                    acc += D[3 * i + j, 3 * k + l] * G[k, l]
                P[i, j] = acc
            V = vol[e]
            energy = 0.0
            for i, j in ti.static(ti.ndrange(3, 3)):
                energy += P[i, j] * G[i, j]
            scatter_gradient(R @ P, Bm, scale * V, out_g, e)
            out_e[e] = 0.5 * scale * V * energy

    kernels = dict(energy=energy, det=det, gradient=gradient, hessian=hessian, corotate=corotate,
                   energy_gradient=energy_gradient, rest_product=rest_product)
    _KERNEL_CACHE[key] = kernels
    return kernels


def _rotation_kernels() -> dict:
    """Model-independent kernels of linear tets: element polar rotations, the corotated rest
    stiffness from given rotations, node rotations (one thread per element or node, each
    writing its own slots: bit-reproducible whatever the number of threads)."""
    arr = ti.types.ndarray()

    @ti.kernel
    def rotations(x: arr, tets: arr, B: arr, out: arr):
        for e in range(tets.shape[0]):
            out[e] = rotation_of(deformation_gradient(x, tets, B, e))

    @ti.kernel
    def corotate_with(tets: arr, rot: arr, rest: arr, out: arr):
        # out_e = Q K⁰_e Qᵀ, Q = diag(R, R, R, R) with R = rot[e]
        for e in range(tets.shape[0]):
            turn_rest_block(rot[e], rest, out, e)

    @ti.kernel
    def nodal(u: arr, ptr: arr, cols: arr, G: arr, out: arr):
        # R_v = polar(F_v), F_v = Σ_e∋v V_e F_e / Σ_e∋v V_e = I + Σ_w u_w ⊗ G_vw over the node's
        # neighbours w in a fixed order (Body._node_gradient_operator); identity if near singular
        for v in range(ptr.shape[0] - 1):
            F = ti.Matrix.identity(float, 3)
            for p in range(ptr[v], ptr[v + 1]):
                uw = u[cols[p]]
                for i, j in ti.static(ti.ndrange(3, 3)):
                    F[i, j] += uw[i] * G[p, j]
            R = ti.Matrix.identity(float, 3)
            if ti.abs(F.determinant()) > 1e-8:
                R = polar_rotation(F)
            for i, j in ti.static(ti.ndrange(3, 3)):
                out[v, i, j] = R[i, j]

    return dict(rotations=rotations, corotate_with=corotate_with, nodal=nodal)


_ROTATION_KERNELS = _rotation_kernels()
