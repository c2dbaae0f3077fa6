"""The quadratic (10-node) tetrahedron: shape functions, quadrature, mass, and the element
(:class:`QuadraticTet`; its Taichi kernels are in :mod:`softsim.elements.quadratic_kernels`).

Node order is VTK's ``VTK_QUADRATIC_TETRA``: corners 0, 1, 2, 3, then the mid-edge nodes of the
edges (0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3) (:data:`EDGES`). With barycentric
coordinates λ₀..λ₃ the shape functions are

    N_a = λ_a (2 λ_a − 1)            (corner a)
    N_(ij) = 4 λ_i λ_j               (mid-edge node of edge (i, j))

and the element is isoparametric: X(ξ) = Σ_a N_a(ξ) X_a, so a mid-edge node moved off the
straight midpoint (a boundary snapped to a curved surface) gives a curved element. Everything is
evaluated at quadrature points q with the isoparametric shape-function gradients
B_qa = ∂N_a/∂X = J_q⁻ᵀ ∂N_a/∂ξ (J_q = ∂X/∂ξ) and weights W_q = w_q det J_q (m³):

    F_q = I + Σ_a u_a ⊗ B_qa,    E_e = Σ_q W_q Ψ(F_q),
    ∂E_e/∂u_(a,i) = Σ_q W_q Σ_j P_ij(F_q) B_qa,j,
    ∂²E_e/∂u_(a,i)∂u_(b,k) = Σ_q W_q Σ_jl B_qa,j ∂P_ij/∂F_kl(F_q) B_qb,l.

Quadrature (stiffness, forces, energy)
--------------------------------------
The default is the 4-point, degree-2 rule with positive weights (Keast 1986 rule 2, the Hammer–
Stroud rule: the 4 permutations of λ = (a, b, b, b), a = (5 + 3√5)/20, b = (5 − √5)/20, weight
V/4 each). Why it is enough:

- On a straight element B is linear, so the small-strain stiffness Bᵀ C B is a degree-2 polynomial:
  the rule integrates linear elasticity *exactly*; the stable neo-Hookean and corotational models
  coincide with it at small strain, so the element is the exactly integrated P2 element there
  (patch test, convergence rates).
- Degree 2k − 2 = 2 is the degree finite-element theory asks for to keep the optimal rates of a
  degree-k element (Ciarlet 1978, Thm 4.1.6); a higher rule changes the error constant, not the rate.
- 4 points × 6 strain components = 24 = 30 − 6 constraints: one element has exactly the six rigid
  zero-energy modes (no hourglass mode; checked in the tests).
- Positive weights: the element energy is a positive combination of pointwise energies, so a
  pointwise-stable model stays stable and the element's energy is bounded below like Ψ.

The exact integral of the stable neo-Hookean energy on a straight P2 element has degree 6 (J is
cubic in F, F linear in X, and (J − α)² appears); ``quadrature_degree=6`` (or any degree, a
Stroud conical-product rule with positive weights, :func:`quadrature_rule`) integrates it exactly,
at 16× the points. The tests check both: the degree-6 rule gives the exact energy of a quadratic
field with ~10 % strain variations, and the default rule is within 1e-3 of it there; at the
strains of the cantilever scene the two rules' tip deflections agree to 5e-6 (1.4e-5 at ν = 0.3).

Mass
----
Consistent: M_ab = ∫ ρ N_a N_b dV (degree 4 on a straight element), integrated with the degree-5
conical-product rule (27 points, exact on straight elements). Lumped: row-sum lumping of P2 gives
*negative* corner masses (−ρV/20), so the lumped masses are HRZ (Hinton, Rock, Zienkiewicz 1976):
the diagonal of the consistent matrix scaled to the element mass, ρV/36 per corner and 4ρV/27 per
mid-edge node on a straight element (all positive, Σ = ρV). A uniform body force (gravity) is
applied with the consistent nodal weights ∫ ρ N_a dV (−ρV/20 per corner, ρV/5 per mid-edge node),
the only weights that keep the load variationally consistent (and the static deflection optimal).
With HRZ inertia that pairing is not exact in free fall (the node accelerations g·∫N_a/m_a are
−1.8 g at corners and 1.35 g at mid-edge nodes: a self-equilibrated load whose strain is of order
ρ g h / E, vanishing with the element size h); with the consistent mass matrix it is exact.
Measured on the cantilever scene: gravity on the HRZ masses instead moves the tip by +0.09 % of
Timoshenko on 10×1×1 cells and +0.02 % on 20×2×2.
"""
import math

import numpy as np
import taichi as ti

from ..errors import MeshError
from .base import Element
from .quadratic_kernels import DOFS, NODES, kernels_for  # noqa: F401  (DOFS, kernels_for: public here before)

#: Corner pairs of the mid-edge nodes 4..9 (VTK_QUADRATIC_TETRA order).
EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))
#: Default quadrature degree of the stiffness, forces and energy (the 4-point rule).
DEFAULT_QUADRATURE_DEGREE = 2
#: Degree of the rule used for volumes and mass matrices (exact for N_a N_b on straight elements).
MASS_QUADRATURE_DEGREE = 5

# ∂λ/∂ξ for ξ = (λ₁, λ₂, λ₃), λ₀ = 1 − ξ₁ − ξ₂ − ξ₃
_DLAMBDA = np.vstack([-np.ones(3), np.eye(3)])


def shape_functions(bary) -> np.ndarray:
    """The ten shape functions at barycentric points ``bary`` (q, 4), shape (q, 10)."""
    lam = np.asarray(bary, dtype=np.float64).reshape(-1, 4)
    corners = lam * (2.0 * lam - 1.0)
    edges = np.stack([4.0 * lam[:, i] * lam[:, j] for i, j in EDGES], axis=1)
    return np.concatenate([corners, edges], axis=1)


def shape_gradients_reference(bary) -> np.ndarray:
    """∂N_a/∂ξ_k at barycentric points ``bary`` (q, 4), shape (q, 10, 3) (ξ = λ₁, λ₂, λ₃)."""
    lam = np.asarray(bary, dtype=np.float64).reshape(-1, 4)
    q = len(lam)
    dN = np.zeros((q, NODES, 4))                      # ∂N_a/∂λ_c
    for a in range(4):
        dN[:, a, a] = 4.0 * lam[:, a] - 1.0
    for e, (i, j) in enumerate(EDGES):
        dN[:, 4 + e, i] = 4.0 * lam[:, j]
        dN[:, 4 + e, j] = 4.0 * lam[:, i]
    return dN @ _DLAMBDA


def quadrature_rule(degree: int = DEFAULT_QUADRATURE_DEGREE):
    """A quadrature rule on the reference tetrahedron exact for polynomials of ``degree``.

    Degree ≤ 2: the 4-point Keast/Hammer–Stroud rule. Higher: the Stroud conical-product rule
    (Gauss–Jacobi points on the collapsed cube, n = ⌈(degree + 1)/2⌉ per direction, n³ points,
    positive weights).

    Returns
    -------
    bary : (q, 4) array
        Barycentric coordinates of the points.
    weights : (q,) array
        Weights summing to 1/6 (the reference volume).
    """
    degree = int(degree)
    if degree < 1:
        raise ValueError(f"quadrature degree must be >= 1, got {degree}")
    if degree <= 2:
        a, b = (5.0 + 3.0 * math.sqrt(5.0)) / 20.0, (5.0 - math.sqrt(5.0)) / 20.0
        bary = np.full((4, 4), b)
        np.fill_diagonal(bary, a)
        return bary, np.full(4, 1.0 / 24.0)
    from scipy.special import roots_jacobi
    n = (degree + 2) // 2
    xu, wu = roots_jacobi(n, 2.0, 0.0)
    xv, wv = roots_jacobi(n, 1.0, 0.0)
    xw, ww = roots_jacobi(n, 0.0, 0.0)
    u, v, w = (1.0 + xu) / 2.0, (1.0 + xv) / 2.0, (1.0 + xw) / 2.0
    U, V, W = np.meshgrid(u, v, w, indexing="ij")
    weights = np.einsum("i,j,k->ijk", wu / 8.0, wv / 4.0, ww / 2.0).ravel()
    xi1 = U.ravel()
    xi2 = (V * (1.0 - U)).ravel()
    xi3 = (W * (1.0 - U) * (1.0 - V)).ravel()
    bary = np.column_stack([1.0 - xi1 - xi2 - xi3, xi1, xi2, xi3])
    return bary, weights


def isoparametric_geometry(node_positions, bary, weights):
    """Shape-function gradients and weights of every element at the points of a rule.

    Parameters
    ----------
    node_positions : (m, 10, 3) array
        Rest positions of the nodes of each element, m.
    bary, weights : arrays
        A rule of :func:`quadrature_rule`.

    Returns
    -------
    B : (m, q, 10, 3) array
        ∂N_a/∂X at each point, 1/m.
    W : (m, q) array
        w_q det J_q, m³ (Σ_q W = element volume).
    det_J : (m, q) array
        det(∂X/∂ξ) at each point (6 V on a straight element).
    """
    G = shape_gradients_reference(bary)                            # (q, 10, 3)
    J = np.einsum("eai,qak->eqik", node_positions, G)              # ∂X_i/∂ξ_k
    det_J = np.linalg.det(J)
    if not np.all(det_J > 0):
        e = int(np.argwhere(~(det_J > 0))[0, 0])
        raise MeshError(f"quadratic element {e} is inverted or degenerate at a quadrature point "
                        f"(det ∂X/∂ξ = {det_J[e].min():.3g}): its mid-edge nodes are too far from the "
                        "straight edge midpoints")
    B = np.einsum("qak,eqkj->eqaj", G, np.linalg.inv(J))
    return B, weights[None, :] * det_J, det_J


def element_mass_matrices(node_positions, density) -> np.ndarray:
    """Consistent element mass matrices ∫ ρ N_a N_b dV, (m, 10, 10) kg (scalar, per node pair)."""
    bary, w = quadrature_rule(MASS_QUADRATURE_DEGREE)
    _, W, _ = isoparametric_geometry(node_positions, bary, w)
    N = shape_functions(bary)                                      # (q, 10)
    return np.einsum("e,eq,qa,qb->eab", np.asarray(density, float), W, N, N)


def hrz_lumped_masses(element_mass) -> np.ndarray:
    """HRZ lumping: each element's consistent diagonal scaled to its total mass, (m, 10) kg."""
    diag = np.einsum("eaa->ea", element_mass)
    total = element_mass.sum(axis=(1, 2))
    return diag * (total / diag.sum(axis=1))[:, None]


def body_force_weights(node_positions, density) -> np.ndarray:
    """Consistent nodal weights of a uniform body force ∫ ρ N_a dV, (m, 10) kg (corners negative)."""
    bary, w = quadrature_rule(MASS_QUADRATURE_DEGREE)
    _, W, _ = isoparametric_geometry(node_positions, bary, w)
    return np.einsum("e,eq,qa->ea", np.asarray(density, float), W, shape_functions(bary))


class QuadraticTet(Element):
    """The quadratic (10-node) tetrahedron of a mesh: shape-function gradients and weights at the
    quadrature points of a rule of ``quadrature_degree`` (:func:`quadrature_rule`), HRZ-lumped
    masses, consistent body-force weights (see the module docstring and :class:`Element`).
    Assembled, not matrix-free: one rotation per element (of its volume-averaged F)."""

    order, nodes = 2, NODES
    determinant_site = " at a quadrature point"
    takes_quadrature_degree = True

    def __init__(self, mesh, model_name, u, mu, lam, density, quadrature_degree=DEFAULT_QUADRATURE_DEGREE):
        super().__init__(mesh, model_name, u, mu, lam, density)
        m, fp = mesh.n_tets, u.dtype
        X = mesh.vertices[mesh.tets]                                  # (m, 10, 3)
        self.quadrature_degree = int(quadrature_degree)
        bary, w = quadrature_rule(self.quadrature_degree)
        B, W, _ = isoparametric_geometry(X, bary, w)                  # (m, q, 10, 3), (m, q)
        self.quadrature_points = bary
        self._X = X
        self._element_mass = element_mass_matrices(X, self.density)  # (m, 10, 10) kg
        self.rest_volumes = self._element_mass.sum(axis=(1, 2)) / self.density
        self._Bq, self._Wq = B, W
        self.tets = ti.ndarray(ti.i32, shape=(m, NODES))
        self.Bq = ti.ndarray(fp, shape=B.shape)
        self.Wq = ti.ndarray(fp, shape=W.shape)
        self.tets.from_numpy(mesh.tets.astype(np.int32))
        self.Bq.from_numpy(B.astype(self.dtype))
        self.Wq.from_numpy(W.astype(self.dtype))
        # the root-mean-square shape-function gradient of each node over the quadrature points,
        # (m, 10, 3) 1/m: the gradient scale the solver's round-off floor reads
        self.gradients = np.sqrt(np.mean(B ** 2, axis=1)).astype(self.dtype).astype(np.float64)
        self.geometry = (self.Bq, self.Wq)
        self.corotation_geometry = (self.Bq, self.Wq)
        self.kernels = kernels_for(model_name)
        self._node_average = None

    # ------------------------------------------------------------------ masses
    def element_mass_matrices(self):
        return self._element_mass

    def lumped_masses(self):
        return np.bincount(self.mesh.tets.ravel(), hrz_lumped_masses(self._element_mass).ravel(),
                           minlength=self.n_vertices)

    def body_force_masses(self):
        return np.bincount(self.mesh.tets.ravel(), body_force_weights(self._X, self.density).ravel(),
                           minlength=self.n_vertices)

    # ------------------------------------------------------------------ deformation
    def quadrature_deformation_gradients(self, displacements):
        """F at every quadrature point, (m, q, 3, 3) (NumPy, float64)."""
        u = displacements[self.mesh.tets]                               # (m, 10, 3)
        return np.eye(3) + np.einsum("eai,eqaj->eqij", u, self._Bq)

    def point_deformation_gradients(self, positions, displacements):
        return self.quadrature_deformation_gradients(displacements)

    def deformation_gradients(self, positions, displacements):
        F = self.quadrature_deformation_gradients(displacements)
        return np.einsum("eq,eqij->eij", self._Wq, F) / self._Wq.sum(axis=1)[:, None, None]

    def node_rotations(self, positions, displacements):
        if self._node_average is None:
            import scipy.sparse as sp
            rows = self.mesh.tets.ravel()
            cols = np.repeat(np.arange(self.n_tets), NODES)
            weights = np.repeat(self.rest_volumes, NODES)
            A = sp.csr_matrix((weights, (rows, cols)), shape=(self.n_vertices, self.n_tets))
            self._node_average = sp.diags(1.0 / np.maximum(np.asarray(A.sum(axis=1)).ravel(), 1e-300)) @ A
        F = self.deformation_gradients(positions, displacements).reshape(self.n_tets, 9)
        Fv = (self._node_average @ F).reshape(-1, 3, 3)
        U, _, Vt = np.linalg.svd(Fv)
        flip = np.linalg.det(U) * np.linalg.det(Vt) < 0
        U[flip, :, 2] *= -1.0
        R = U @ Vt
        singular = ~(np.abs(np.linalg.det(Fv)) > 1e-8)
        R[singular] = np.eye(3)
        return R
