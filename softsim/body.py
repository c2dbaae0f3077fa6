"""`SoftBody`: the state of a deformable body, and its elastic energy, forces and stiffness.

Degrees of freedom are vertex positions in metres, flattened as ``dof = 3 * vertex + axis``. The
body keeps the state (mesh, material per region, positions and displacements on the host and on
the device, masses); its element (:mod:`softsim.elements`: linear 4-node or quadratic 10-node
tetrahedra, picked from the mesh) owns the geometry and the Taichi kernels, and the body's
methods delegate to it. Per-element results are gathered per vertex / per matrix entry in a
fixed order, so results are bit-for-bit reproducible whatever the number of threads.
"""
import numpy as np
import taichi as ti

from .backend import ensure_initialized, settings
from .elements import element_type
from .errors import InvertedElementError
from .material import Material, get_model
from .mesh.tetmesh import TetMesh


def _per_region(material, regions: np.ndarray) -> dict:
    if isinstance(material, Material):
        return {int(r): material for r in np.unique(regions)}
    table = {int(k): v for k, v in dict(material).items()}
    missing = sorted(set(np.unique(regions).tolist()) - set(table))
    if missing:
        raise ValueError(f"no material given for region label(s) {missing}; materials cover {sorted(table)}")
    return table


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
    element : softsim.elements.Element
        The element type of the mesh, bound to this body's device displacements ``u``.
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
        kind, options = element_type(mesh, order, quadrature_degree)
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
        per_element = {name: np.array([getattr(self.materials[int(r)], name) for r in mesh.regions])
                       for name in ("shear_modulus", "lame_lambda", "density")}
        fp = ti.f64 if settings()["precision"] == "float64" else ti.f32
        self.dtype = np.float64 if fp == ti.f64 else np.float32
        # Kernels see displacements u = x − X, not positions: F = I + Σ_a u_a ⊗ B_a keeps its
        # relative precision in float32 too (absolute positions would lose it to the offset).
        self.u = ti.ndarray(fp, shape=3 * n)   # flat (3 n,): softsim.elements.kinematics
        self.element = kind(mesh, self.model_name, self.u, per_element["shear_modulus"], per_element["lame_lambda"],
                            per_element["density"], **options)
        self.mu, self.lam = self.element.mu, self.element.lam       # Lamé parameters on the device
        self.masses = self.element.lumped_masses()
        self.body_force_masses = self.element.body_force_masses()
        self._positions = mesh.vertices.copy()
        self._displacements = np.zeros((n, 3))
        self._uploaded = np.zeros((n, 3), dtype=self.dtype)   # what the kernels' u holds
        self.element.upload(self._uploaded)
        #: Counts :meth:`set_materials` calls (what caches of elastic quantities are keyed on).
        self.material_version = 0

    def set_materials(self, materials: dict):
        """Change the elastic parameters of some regions in place (calibration: a new Young's
        modulus or Poisson ratio per region, without building a new body).

        Parameters
        ----------
        materials : dict[int, Material]
            New material of each given region label; the others keep theirs. Each must use the
            body's model and keep its region's density (masses and body forces are made once).

        Raises
        ------
        ValueError
            For an unknown region label, another model or another density.
        """
        table = {int(k): v for k, v in dict(materials).items()}
        for region, mat in table.items():
            if region not in self.materials:
                raise ValueError(f"no region {region} in this body; its regions are {sorted(self.materials)}")
            if not isinstance(mat, Material):
                raise TypeError(f"region {region}: expected a softsim Material, got {type(mat).__name__}")
            if mat.model != self.model_name:
                raise ValueError(f"region {region}: material model {mat.model!r} differs from the body's "
                                 f"{self.model_name!r}")
            if mat.density != self.materials[region].density:
                raise ValueError(f"region {region}: set_materials cannot change the density "
                                 f"({self.materials[region].density} -> {mat.density} kg/m^3): the masses "
                                 "are made once; build a new SoftBody")
        self.materials.update(table)
        element = self.element
        regions = self.mesh.regions
        for region, mat in table.items():
            mask = regions == region
            element.shear_moduli[mask] = mat.shear_modulus
            element.lame_lambdas[mask] = mat.lame_lambda
        element.mu.from_numpy(element.shear_moduli.astype(self.dtype))
        element.lam.from_numpy(element.lame_lambdas.astype(self.dtype))
        element.version += 1           # per-element stiffnesses of the matrix-free products are stale
        element._rest_hess = None      # the rest stiffness is made again with the new parameters
        self.material_version += 1     # the elastic term's energy and gradient cache is stale
        self._positions = self._positions.copy()   # a new buffer: element Hessians held for it are stale

    @property
    def order(self) -> int:
        return self.element.order

    @property
    def nodes_per_element(self) -> int:
        return self.element.nodes

    @property
    def rest_volumes(self) -> np.ndarray:
        return self.element.rest_volumes

    @property
    def elem_hess(self):
        """The element Hessians last computed (a Taichi ndarray of m·(3k)² values, e = slot // (3k)²)."""
        return self.element.elem_hess

    @property
    def _kernels(self) -> dict:
        return self.element.kernels

    def mass_matrix(self, lumped: bool = False):
        """The vertex mass matrix, an (n, n) scipy CSR matrix in kg (the same for each axis:
        the dof matrix is ``kron(M, I₃)``).

        ``lumped=False``: consistent, M_ab = Σ_e ∫ ρ N_a N_b dV (exact; linear: ρV/20 (1 + δ_ab)).
        ``lumped=True``: the diagonal of :attr:`masses` (linear: ρV/4 per vertex; quadratic: HRZ).
        """
        import scipy.sparse as sp
        if lumped:
            return sp.diags(self.masses).tocsr()
        tets, k = self.mesh.tets, self.nodes_per_element
        rows = np.repeat(tets, k, axis=1).ravel()
        cols = np.tile(tets, (1, k)).ravel()
        Me = self.element.element_mass_matrices()
        return sp.csr_matrix((Me.ravel(), (rows, cols)), shape=(self.n_vertices, self.n_vertices))

    # ------------------------------------------------------------------ state
    @property
    def positions(self) -> np.ndarray:
        """Current vertex positions, (n, 3) metres (a copy)."""
        return self._positions.copy()

    @positions.setter
    def positions(self, value):
        x = self._checked(value, "positions")
        self._set(x, x - self.mesh.vertices)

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
        u = self._checked(value, "displacements")
        self._set(self.mesh.vertices + u, u)

    def set_positions_and_displacements(self, positions, displacements):
        """Put back a state the body had: positions and displacements (n, 3) m, both bit for bit.

        Either setter alone derives the other array (``rest + u`` or ``x − rest``), which rounds;
        a saved state (:class:`~softsim.state.SimState`) restored through this one holds exactly
        the bits it held, so a solve that starts from it repeats the original.

        Raises
        ------
        InvertedElementError
            For non-finite values.
        ValueError
            If the displacements are not the positions minus the rest positions (beyond
            rounding: 4 ulp of the larger of |x| and |rest|).
        """
        x, u = self._checked(positions, "positions"), self._checked(displacements, "displacements")
        rest = self.mesh.vertices
        mismatch = np.abs(x - rest - u) > 4 * np.finfo(float).eps * np.maximum(np.abs(x), np.abs(rest))
        if mismatch.any():
            v = int(np.flatnonzero(mismatch.any(axis=1))[0])
            raise ValueError(f"the displacements are not the positions minus the rest positions (vertex {v}: "
                             f"x − X = {(x - rest)[v].tolist()} m, u = {u[v].tolist()} m)")
        self._set(x, u)

    def _checked(self, value, what) -> np.ndarray:
        """A finite (n, 3) float64 copy of ``value`` (``what``: for the error)."""
        value = np.array(value, dtype=np.float64).reshape(self.n_vertices, 3)
        if not np.all(np.isfinite(value)):
            raise InvertedElementError(f"refusing to set non-finite vertex {what}")
        return value

    def _set(self, positions, displacements):
        self._positions, self._displacements = positions, displacements
        self._upload_displacements()

    def _upload_displacements(self):
        """Copy the displacements into the kernels' ``u`` unless it holds these bits already (a
        solver sets the same state several times per step; the copy is the costly part)."""
        device = np.ascontiguousarray(self._displacements, dtype=self.dtype)
        if not np.array_equal(device.view(np.uint8), self._uploaded.view(np.uint8)):   # bits, not values
            self.element.upload(device)
            self._uploaded = device.copy()

    @property
    def rest_positions(self) -> np.ndarray:
        return self.mesh.vertices

    def device_displacements(self, displacements, out=None):
        """Displacements (n, 3) m in a flat (3 n,) Taichi ndarray laid out as ``u`` (``out`` if given,
        overwritten), e.g. a reference state of the element's matrix-free rest-stiffness product."""
        if out is None:
            out = ti.ndarray(self.u.dtype, shape=self.n_dofs)
        out.from_numpy(np.ascontiguousarray(displacements, dtype=self.dtype).reshape(self.n_dofs))
        return out

    # ------------------------------------------------------------------ physics (the element's kernels)
    def element_energies(self) -> np.ndarray:
        """Elastic energy of each element at the current positions, in J."""
        return self.element.energies()

    def elastic_energy(self) -> float:
        """Total elastic energy in J (summed in a fixed order)."""
        return float(np.sum(self.element_energies()))

    def elastic_gradient(self) -> np.ndarray:
        """∂E/∂x, (n, 3) in N (the negative of the elastic forces)."""
        return self.element.gradient()

    def elastic_energy_and_gradient(self):
        """Elastic energy (J) and ∂E/∂x ((n, 3) N) from one kernel pass where the element has a
        fused kernel: the same values as :meth:`elastic_energy` and :meth:`elastic_gradient`."""
        return self.element.energy_and_gradient()

    def compute_element_hessians(self):
        """Fill :attr:`elem_hess` with each element's 12×12 (quadratic: 30×30) ∂²E/∂x² (local dof =
        3 a + axis, a the element's node)."""
        self.element.compute_hessians()

    def element_hessians(self) -> np.ndarray:
        """Compute the element Hessians and return them, (m, 12, 12) ((m, 30, 30) quadratic)."""
        self.compute_element_hessians()
        return self.element_hessians_array()

    def element_hessians_array(self) -> np.ndarray:
        """The element Hessians last computed, as an (m, 12, 12) array ((m, 30, 30) quadratic)."""
        return self.element.hessians_array()

    def projected_element_hessians(self) -> np.ndarray:
        """The element Hessians last computed, each indefinite one projected to the nearest SPD
        matrix (:meth:`Element.projected_hessians <softsim.elements.base.Element.projected_hessians>`;
        ``last_projection_count`` says how many were decomposed)."""
        H, self.last_projection_count = self.element.projected_hessians(self._positions, self._displacements)
        return H

    def rest_element_hessians(self) -> np.ndarray:
        """Each element's stiffness at the rest state (linear elasticity; positive semi-definite),
        (m, 12, 12) N/m ((m, 30, 30) quadratic). Leaves the current state and ``elem_hess`` untouched."""
        k = self.element.block
        return self.element.rest_hessians().to_numpy().astype(np.float64).reshape(self.n_tets, k, k)

    def corotated_rest_hessians(self) -> np.ndarray:
        """The rest stiffness of each element turned by its polar rotation R at the current
        positions, Q K⁰ Qᵀ with Q = diag(R, ..., R) (SOFA's corotational stiffness; PSD like K⁰),
        (m, 12, 12) N/m; quadratic elements: one rotation per element, of its volume-averaged F."""
        k = self.element.block
        return self.compute_corotated_rest_hessians().to_numpy().astype(np.float64).reshape(self.n_tets, k, k)

    def compute_corotated_rest_hessians(self, rotations=None, out=None):
        """As :meth:`corotated_rest_hessians`, left in a Taichi ndarray laid out as ``elem_hess``
        (``out``, or a buffer of the element overwritten by the next call); ``rotations``: element
        rotations of :meth:`compute_element_rotations` instead of those at the current positions."""
        return self.element.corotated_rest_hessians(rotations, out)

    def compute_element_rotations(self, out=None):
        """The polar rotation R_e of every element's F at the current positions (identity where F
        is near singular), a Taichi (m, 3, 3) ndarray (``out`` if given). Linear tets only."""
        return self.element.element_rotations(out)

    def nodal_rotations(self) -> np.ndarray:
        """A rotation per node, (n, 3, 3): the polar rotation of the volume-weighted mean
        deformation gradient of the node's elements (F_v = Σ_e∋v V_e F_e / Σ_e∋v V_e; the
        identity where F_v is near singular). The rotation field a warped (corotated)
        factorisation is turned by (:mod:`softsim.solver.strategy.preconditioner`)."""
        return self.element.node_rotations(self._positions, self._displacements)

    def deformation_gradients(self) -> np.ndarray:
        """F of every element, (m, 3, 3). Quadratic elements: the volume average of F over the
        element (Σ_q W_q F_q / Σ_q W_q; F varies linearly inside a straight P2 element)."""
        return self.element.deformation_gradients(self._positions, self._displacements)

    def quadrature_deformation_gradients(self) -> np.ndarray:
        """Quadratic elements: F at every quadrature point, (m, q, 3, 3) (NumPy, float64)."""
        return self.element.quadrature_deformation_gradients(self._displacements)

    def element_determinants(self) -> np.ndarray:
        """det F of every element at the current positions (quadratic elements: the smallest
        det F over the element's quadrature points)."""
        return self.element.determinants()

    def check_elements(self, where: str = ""):
        """Raise :class:`InvertedElementError` if an element is inverted (det F ≤ 0) and the
        material cannot represent it, or if any element quantity is not finite. A material that
        represents inversion needs no determinant on linear tets: positions are finite (the setters
        refuse others) and a solve checks its energy is finite."""
        if self.allows_inversion and not self.element.checks_finiteness:
            return
        J = self.element_determinants()
        bad = ~np.isfinite(J)
        if bad.any():
            raise InvertedElementError(f"{where}non-finite deformation in element {int(np.flatnonzero(bad)[0])}")
        if not self.allows_inversion and (J <= 0).any():
            e = int(np.argmin(J))
            raise InvertedElementError(
                f"{where}element {e} inverted{self.element.determinant_site} (det F = {J[e]:.3g}) and the "
                f"{self.model_name} model cannot handle inversion; use a model that supports inversion "
                "(stable_neo_hookean) or smaller load steps")
