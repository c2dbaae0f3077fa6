"""The quadratic (10-node) tetrahedron: shape functions and quadrature are exact where they must
be, its gradient and Hessian are the derivatives of its energy, rigid motions are free, the patch
tests pass (affine fields give uniform F; a quadratic field is reproduced and its energy is
exact), the masses are right, and inversion / projection / corotation behave as for linear tets."""
import numpy as np
import pytest
from _quadratic_helpers import jittered_box, to_quadratic

import softsim
from softsim.body import SoftBody
from softsim.elements import quadratic
from softsim.errors import InvertedElementError
from softsim.material import Material
from softsim.solver.assembly import StiffnessAssembler

MODELS = ["stable_neo_hookean", "corotational"]
E, NU, RHO = 2e5, 0.42, 1070.0


def body_of(mesh, model="stable_neo_hookean", **kw):
    return SoftBody(mesh, Material(E, NU, RHO, model=model), **kw)


@pytest.fixture(scope="module")
def mesh():
    return to_quadratic(jittered_box(cells=(1, 1, 1)))          # 6 tets, 27 nodes, 81 dofs


def deformed(body, seed, amplitude=1.5e-4):
    rng = np.random.default_rng(seed)
    body.positions = body.rest_positions + amplitude * rng.standard_normal(body.rest_positions.shape)
    assert body.element_determinants().min() > 0
    return body


# ---------------------------------------------------------------------- shape functions, quadrature
@pytest.mark.parametrize("degree", [2, 3, 4, 5, 6])
def test_quadrature_rule_is_exact_to_its_degree_with_positive_weights(degree):
    bary, w = quadratic.quadrature_rule(degree)
    assert np.all(w > 0) and np.all(bary >= 0)
    assert np.isclose(w.sum(), 1.0 / 6.0, rtol=1e-14)
    from math import factorial
    xi = bary[:, 1:]
    for p in range(degree + 1):
        for q in range(degree + 1 - p):
            for r in range(degree + 1 - p - q):
                # ∫ ξ₁^p ξ₂^q ξ₃^r over the reference tet = p! q! r! / (p + q + r + 3)!
                exact = factorial(p) * factorial(q) * factorial(r) / factorial(p + q + r + 3)
                assert np.isclose(np.dot(w, xi[:, 0] ** p * xi[:, 1] ** q * xi[:, 2] ** r), exact, rtol=1e-12,
                                  atol=1e-16), (p, q, r)


def test_shape_functions_interpolate_nodes_and_reproduce_quadratics():
    nodes = np.vstack([np.eye(4), [(np.eye(4)[i] + np.eye(4)[j]) / 2 for i, j in quadratic.EDGES]])
    assert np.allclose(quadratic.shape_functions(nodes), np.eye(10), atol=1e-15)
    rng = np.random.default_rng(0)
    pts = rng.dirichlet(np.ones(4), 20)
    N = quadratic.shape_functions(pts)
    assert np.allclose(N.sum(axis=1), 1.0)
    f = lambda lam: 1.0 + lam[:, 1] - 2 * lam[:, 2] ** 2 + 3 * lam[:, 1] * lam[:, 3]   # a quadratic
    assert np.allclose(N @ f(nodes), f(pts), atol=1e-14)
    # gradients: central differences of N along ξ
    G, h = quadratic.shape_gradients_reference(pts), 1e-6
    for k in range(3):
        d = np.zeros(4)
        d[k + 1], d[0] = h, -h
        fd = (quadratic.shape_functions(pts + d) - quadratic.shape_functions(pts - d)) / (2 * h)
        assert np.allclose(G[:, :, k], fd, atol=1e-8)


# ---------------------------------------------------------------------- derivatives
@pytest.mark.parametrize("model", MODELS)
def test_gradient_matches_finite_differences_of_energy(mesh, model):
    body = deformed(body_of(mesh, model), seed=1)
    x0 = body.positions.ravel()
    g = body.elastic_gradient().ravel()
    h = 1e-8
    g_fd = np.zeros_like(g)
    dofs = np.random.default_rng(0).choice(len(x0), 30, replace=False)     # 30 of the 81 dofs
    for d in dofs:
        for sign in (1, -1):
            x = x0.copy()
            x[d] += sign * h
            body.positions = x
            g_fd[d] += sign * body.elastic_energy() / (2 * h)
    assert np.linalg.norm(g_fd[dofs] - g[dofs]) / np.linalg.norm(g[dofs]) < 1e-6


@pytest.mark.parametrize("model", MODELS)
def test_assembled_hessian_matches_finite_differences_of_gradient(mesh, model):
    body = deformed(body_of(mesh, model), seed=2)
    assembler = StiffnessAssembler(body)
    x0 = body.positions.ravel()
    body.compute_element_hessians()
    K = assembler.full_matrix(assembler.element_data()).toarray()
    h = 1e-8
    K_fd = np.zeros_like(K)
    dofs = np.random.default_rng(1).choice(len(x0), 20, replace=False)     # 20 columns of 81
    for d in dofs:
        x = x0.copy()
        x[d] += h
        body.positions = x
        gp = body.elastic_gradient().ravel()
        x[d] -= 2 * h
        body.positions = x
        K_fd[:, d] = (gp - body.elastic_gradient().ravel()) / (2 * h)
    assert np.linalg.norm(K_fd[:, dofs] - K[:, dofs]) / np.linalg.norm(K[:, dofs]) < 1e-6
    assert np.allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())


def test_results_are_bit_reproducible(mesh):
    body = deformed(body_of(mesh), seed=3)
    first = (body.element_energies(), body.elastic_gradient(), body.element_hessians())
    again = (body.element_energies(), body.elastic_gradient(), body.element_hessians())
    for a, b in zip(first, again):
        assert np.array_equal(a, b)


# ---------------------------------------------------------------------- invariance, stability
@pytest.mark.parametrize("model", MODELS)
def test_rigid_motion_is_free_of_energy_and_force(mesh, model):
    from scipy.spatial.transform import Rotation
    body = body_of(mesh, model)
    R = Rotation.from_rotvec([0.6, -0.9, 0.4]).as_matrix()
    body.positions = body.rest_positions @ R.T + [0.3, -0.1, 2.0]
    scale = E * 0.02 ** 2                                      # N
    assert abs(body.elastic_energy()) < 1e-12 * scale * 0.02
    assert np.abs(body.elastic_gradient()).max() < 1e-10 * scale
    body.positions = body.rest_positions * 1.01
    assert body.elastic_energy() > 1e-8 * scale * 0.02


def test_rest_stiffness_has_only_the_six_rigid_zero_modes(mesh):
    """4 points × 6 strains = 24 = 30 − 6: no hourglass mode in any element."""
    w = np.linalg.eigvalsh(body_of(mesh).rest_element_hessians())
    top = w.max(axis=1, keepdims=True)
    assert np.all(w >= -1e-10 * top)
    assert np.all((w < 1e-9 * top).sum(axis=1) == 6)


# ---------------------------------------------------------------------- patch tests
def _box_gauss(lo, hi, n=5):
    """Tensor Gauss–Legendre points and weights on a box (exact to degree 2n − 1 per axis)."""
    x, w = np.polynomial.legendre.leggauss(n)
    axes = [(lo[k] + (hi[k] - lo[k]) * (x + 1) / 2, w * (hi[k] - lo[k]) / 2) for k in range(3)]
    P = np.stack(np.meshgrid(*[a[0] for a in axes], indexing="ij"), -1).reshape(-1, 3)
    W = np.einsum("i,j,k->ijk", *[a[1] for a in axes]).ravel()
    return P, W


SIZE = np.array([0.02, 0.015, 0.01])
A = np.array([[0.02, -0.01, 0.015], [0.005, -0.03, 0.01], [0.01, 0.02, 0.025]])


def quadratic_field(X):
    """u(X) = A X + c + quadratic terms, m (a smooth field with a varying strain)."""
    x, y, z = (X / SIZE).T
    q = np.stack([0.3 * x * y - 0.2 * z ** 2, 0.25 * x ** 2 + 0.1 * y * z, -0.15 * x * z + 0.2 * y ** 2], 1)
    return X @ A.T + 1e-4 + 1e-3 * q


def quadratic_field_gradient(X):
    x, y, z = (X / SIZE).T
    o = np.zeros_like(x)
    dq = np.stack([np.stack([0.3 * y, 0.3 * x, -0.4 * z], 1), np.stack([0.5 * x, 0.1 * z, 0.1 * y], 1),
                   np.stack([-0.15 * z, 0.4 * y, -0.15 * x + o], 1)], 1) / SIZE   # (p, i, j) ∂q_i/∂X_j
    return A + 1e-3 * dq


def test_affine_field_gives_the_same_F_at_every_point_and_no_interior_force(mesh):
    """The linear patch test: an affine u = A X + c is reproduced exactly (F = I + A at every
    quadrature point of every element) and uniform stress leaves the interior nodes unloaded."""
    body = body_of(to_quadratic(jittered_box(cells=(2, 2, 2), size=(0.02, 0.02, 0.02))))
    X = body.rest_positions
    body.displacements = X @ A.T + 1e-4
    F = body.quadrature_deformation_gradients()
    assert np.allclose(F, np.eye(3) + A, rtol=0, atol=1e-13)
    mu, lam = body.element.shear_moduli[0], body.element.lame_lambdas[0]
    lp, Fa = lam + mu, np.eye(3) + A
    psi = 0.5 * mu * (np.sum(Fa * Fa) - 3) + 0.5 * lp * (np.linalg.det(Fa) - 1 - mu / lp) ** 2 - 0.5 * mu ** 2 / lp
    assert np.isclose(body.elastic_energy(), psi * body.rest_volumes.sum(), rtol=1e-12)
    interior = np.setdiff1d(np.arange(body.n_vertices), body.mesh.boundary_vertices())
    assert len(interior) > 0
    g = body.elastic_gradient()
    assert np.abs(g[interior]).max() < 1e-10 * np.abs(g).max()


def test_quadratic_field_is_reproduced_and_its_linear_elastic_energy_is_exact():
    """A quadratic displacement is in the P2 space: the nodal interpolant is the field, the
    small-strain energy ½ uᵀ K⁰ u equals ∫ ½ ε : C : ε dV (4-point rule exact for it)."""
    mesh = to_quadratic(softsim.box_mesh((0, 0, 0), SIZE, (2, 2, 1)))
    body = body_of(mesh)
    u = quadratic_field(body.rest_positions)
    body.displacements = u
    F = body.quadrature_deformation_gradients()
    Xq = np.einsum("qa,eai->eqi", quadratic.shape_functions(body.element.quadrature_points), body.rest_positions[mesh.tets])
    assert np.allclose(F - np.eye(3), quadratic_field_gradient(Xq.reshape(-1, 3)).reshape(F.shape), rtol=0, atol=1e-13)
    assembler = StiffnessAssembler(body)
    K0 = assembler.full_matrix(assembler.gather(body.element.rest_hessians()))
    energy = 0.5 * u.ravel() @ (K0 @ u.ravel())
    P, W = _box_gauss(np.zeros(3), SIZE)
    G = quadratic_field_gradient(P)
    eps = 0.5 * (G + G.transpose(0, 2, 1))
    mu, lam = body.element.shear_moduli[0], body.element.lame_lambdas[0]
    exact = np.dot(W, mu * np.einsum("pij,pij->p", eps, eps) + 0.5 * lam * np.trace(eps, axis1=1, axis2=2) ** 2)
    assert np.isclose(energy, exact, rtol=1e-11)


def test_exact_rule_integrates_the_neo_hookean_energy_of_a_quadratic_field():
    """Straight P2 elements and a quadratic field: Ψ(F(X)) is a degree-6 polynomial, which the
    degree-6 rule integrates exactly; the default 4-point rule is close at this strain."""
    mesh = to_quadratic(softsim.box_mesh((0, 0, 0), SIZE, (2, 2, 1)))
    P, W = _box_gauss(np.zeros(3), SIZE)
    F = np.eye(3) + 8 * (quadratic_field_gradient(P) - A)       # strains of ~ 10 %, varying
    body = body_of(mesh, quadrature_degree=6)
    mu, lam = body.element.shear_moduli[0], body.element.lame_lambdas[0]
    lp = lam + mu
    psi = (0.5 * mu * (np.einsum("pij,pij->p", F, F) - 3) + 0.5 * lp * (np.linalg.det(F) - 1 - mu / lp) ** 2
           - 0.5 * mu ** 2 / lp)
    exact = np.dot(W, psi)
    X = body.rest_positions
    body.displacements = 8 * (quadratic_field(X) - X @ A.T - 1e-4)
    assert np.isclose(body.elastic_energy(), exact, rtol=1e-12)
    default = body_of(mesh)
    default.displacements = body.displacements
    assert abs(default.elastic_energy() / exact - 1) < 1e-3


# ---------------------------------------------------------------------- mass
def test_masses_total_rho_v_and_hrz_lumping_is_positive(mesh):
    body = body_of(mesh)
    total = RHO * mesh.volumes().sum()
    assert np.isclose(body.rest_volumes.sum(), mesh.volumes().sum(), rtol=1e-13)
    for m in (body.masses, body.body_force_masses, body.mass_matrix().sum(axis=0).A1,
              body.mass_matrix(lumped=True).diagonal()):
        assert np.isclose(m.sum(), total, rtol=1e-13)
    assert body.masses.min() > 0
    # on every straight element: ρV/36 per corner, 4ρV/27 per mid-edge node (HRZ);
    # −ρV/20 and ρV/5 (consistent body-force weights)
    one = body_of(to_quadratic(softsim.TetMesh(np.array([[0, 0, 0], [1, 0.1, 0], [0.2, 1, 0], [0.1, 0.3, 1.0]]) * 0.01,
                                                np.array([[0, 1, 2, 3]]))))
    V = one.rest_volumes[0]
    assert np.allclose(one.masses, RHO * V * np.r_[np.full(4, 1 / 36), np.full(6, 4 / 27)], rtol=1e-13)
    assert np.allclose(one.body_force_masses, RHO * V * np.r_[np.full(4, -1 / 20), np.full(6, 1 / 5)], rtol=1e-12)


def test_consistent_mass_gives_the_exact_kinetic_energy_of_a_quadratic_velocity_field():
    mesh = to_quadratic(softsim.box_mesh((0, 0, 0), SIZE, (2, 2, 1)))
    body = body_of(mesh)
    v = quadratic_field(body.rest_positions)                   # a velocity field, m/s
    M = body.mass_matrix()
    kinetic = 0.5 * np.einsum("ai,ai->", v, M @ v)
    P, W = _box_gauss(np.zeros(3), SIZE)
    exact = 0.5 * RHO * np.dot(W, np.einsum("pi,pi->p", quadratic_field(P), quadratic_field(P)))
    assert np.isclose(kinetic, exact, rtol=1e-12)
    assert np.allclose(M @ np.ones(body.n_vertices), body.body_force_masses, rtol=1e-12, atol=1e-18)


# ---------------------------------------------------------------------- order, inversion, projection
def test_order_is_inferred_and_a_contradicting_order_is_refused(mesh):
    linear = jittered_box(cells=(1, 1, 1))
    assert body_of(mesh).order == 2 and body_of(linear).order == 1
    with pytest.raises(ValueError, match="to_quadratic"):
        body_of(linear, order=2)
    with pytest.raises(ValueError, match="order=1"):
        body_of(mesh, order=1)
    with pytest.raises(ValueError, match="order must be 1"):
        body_of(mesh, order=3)
    with pytest.raises(ValueError, match="quadrature_degree applies to quadratic"):
        body_of(linear, quadrature_degree=4)
    with pytest.raises(ValueError, match="quadrature degree must be >= 1"):
        body_of(mesh, quadrature_degree=0)


def test_inversion_at_a_quadrature_point_is_refused_by_models_that_cannot_invert(mesh):
    corot, snh = body_of(mesh, "corotational"), body_of(mesh)
    x = mesh.vertices.copy()
    a, b = mesh.tets[0, 0], mesh.tets[0, 1]
    x[mesh.tets[0, 4]] = x[b] + 0.6 * (x[b] - x[a])     # the node of edge (0, 1) pulled past corner 1
    for body in (corot, snh):
        body.positions = x
    assert corot.element_determinants().min() <= 0
    with pytest.raises(InvertedElementError, match="inverted"):
        corot.check_elements()
    snh.check_elements()                                          # survives inversion
    assert np.isfinite(snh.elastic_energy())


def test_projection_makes_every_element_psd_and_keeps_psd_ones(mesh):
    body = body_of(mesh)
    body.positions = body.rest_positions * [0.55, 1.0, 1.0]       # strong compression: indefinite
    H = body.element_hessians()
    P = body.projected_element_hessians()
    assert body.last_projection_count > 0
    w = np.linalg.eigvalsh(P)
    assert w.min() >= -1e-9 * np.abs(w).max()
    psd = np.linalg.eigvalsh(H).min(axis=1) >= -1e-9 * np.abs(H).max()
    assert np.allclose(P[psd], H[psd], rtol=0, atol=1e-9 * np.abs(H).max())


@pytest.mark.parametrize("model", MODELS)
def test_corotated_rest_stiffness_is_exact_for_rigid_rotation_and_psd(mesh, model):
    """One rotation per element (the polar rotation of its volume-averaged F)."""
    from scipy.spatial.transform import Rotation
    body = body_of(mesh, model)
    R = Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix()
    body.positions = body.rest_positions @ R.T + [0.01, 0.02, -0.03]
    K0 = body.rest_element_hessians()
    assert np.allclose(body.corotated_rest_hessians(), body.element_hessians(), rtol=0, atol=1e-9 * np.abs(K0).max())
    deformed(body, seed=4, amplitude=3e-4)
    w = np.linalg.eigvalsh(body.corotated_rest_hessians())
    assert w.min() >= -1e-10 * w.max()
