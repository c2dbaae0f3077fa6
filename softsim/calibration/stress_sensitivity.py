"""∂(internal force)/∂(Lamé parameters) of a body, analytic, per element (linear tets).

The elastic force of a linear tet is g_e[a, i] = V_e Σ_j P_ij(F_e) B_e[a, j] (B the
shape-function gradients), so ∂g/∂μ and ∂g/∂λ only need ∂P/∂μ and ∂P/∂λ at the element's F.
Both shipped models are *linear* in (μ, λ), so these derivatives are exact closed forms and
μ ∂P/∂μ + λ ∂P/∂λ = P (Euler's theorem; the tests check it against the kernels' forces):

Stable neo-Hookean (:mod:`softsim.material.neohookean`), with λ' = λ + μ, α = 1 + μ/λ',
C = cof F, J = det F::

    P = μ F + λ' (J − α) C,   λ' (J − α) = (λ + μ)(J − 1) − μ
    ⇒ P = μ (F + (J − 2) C) + λ (J − 1) C
    ∂P/∂μ = F + (J − 2) C,     ∂P/∂λ = (J − 1) C

Corotational (:mod:`softsim.material.corotational`), F = R S::

    P = 2 μ (F − R) + λ tr(Rᵀ F − I) R
    ∂P/∂μ = 2 (F − R),         ∂P/∂λ = (tr(Rᵀ F) − 3) R

From (μ, λ) to Young's modulus E and Poisson's ratio ν, μ = E / (2 (1 + ν)),
λ = E ν / ((1 + ν)(1 − 2ν))::

    ∂μ/∂E = μ / E,             ∂λ/∂E = λ / E            (so ∂g/∂E = g_region / E)
    ∂μ/∂ν = −μ / (1 + ν),      ∂λ/∂ν = E (1 + 2ν²) / ((1 + ν)(1 − 2ν))²

Quadratic (10-node) elements vary F over the element: not covered here (a clear error).
"""
import numpy as np


def _neohookean(F, J, C):
    return F + (J - 2.0)[:, None, None] * C, (J - 1.0)[:, None, None] * C


def _corotational(F, J, C):
    U, _, Vt = np.linalg.svd(F)
    R = U @ Vt
    flip = np.linalg.det(R) < 0      # det F > 0 for this model; guard the SVD's sign anyway
    if flip.any():
        U[flip, :, 2] *= -1.0
        R[flip] = U[flip] @ Vt[flip]
    trace = np.einsum("eji,eji->e", R, F)
    return 2.0 * (F - R), (trace - 3.0)[:, None, None] * R


#: model name -> function (F, det F, cof F) -> (∂P/∂μ, ∂P/∂λ), each (m, 3, 3).
STRESS_PARAMETER_DERIVATIVES = {"stable_neo_hookean": _neohookean, "corotational": _corotational}


def _cofactor(F):
    c0, c1, c2 = F[:, :, 0], F[:, :, 1], F[:, :, 2]
    return np.stack([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)], axis=2)


def lame_force_derivatives(body):
    """Per-element ∂g/∂μ_e and ∂g/∂λ_e at the body's current positions.

    Returns
    -------
    dmu, dlam : (m, k, 3) arrays
        Element e's contribution to the gradient of the elastic energy (N) per unit of its own
        μ_e and λ_e (1/Pa), at the element's nodes ``body.mesh.tets[e]``.

    Raises
    ------
    NotImplementedError
        For quadratic elements or a model without a closed form here.
    """
    if body.order != 1:
        raise NotImplementedError("parameter sensitivities are implemented for linear (4-node) tets only; "
                                  "a quadratic body varies F over the element")
    derivative = STRESS_PARAMETER_DERIVATIVES.get(body.model_name)
    if derivative is None:
        raise NotImplementedError(f"no closed-form ∂P/∂(μ, λ) for material model {body.model_name!r}; "
                                  f"known: {sorted(STRESS_PARAMETER_DERIVATIVES)}")
    element = body.element
    F = element.deformation_gradients(body.positions, body.displacements)
    J = np.linalg.det(F)
    dP_dmu, dP_dlam = derivative(F, J, _cofactor(F))
    B, V = element.gradients, element.rest_volumes
    dmu = V[:, None, None] * np.einsum("eij,eaj->eai", dP_dmu, B)
    dlam = V[:, None, None] * np.einsum("eij,eaj->eai", dP_dlam, B)
    return dmu, dlam


def scatter(body, element_vectors, elements=None) -> np.ndarray:
    """Sum per-element nodal vectors (m, k, 3) (of ``elements`` only: a bool mask or indices)
    into the body's dofs, (3 n,)."""
    tets = body.mesh.tets
    if elements is not None:
        tets, element_vectors = tets[elements], element_vectors[elements]
    dofs = (3 * tets[:, :, None] + np.arange(3)).ravel()
    return np.bincount(dofs, element_vectors.ravel(), minlength=body.n_dofs)


def material_force_derivatives(body, regions, quantity):
    """∂g/∂p (3 n,) N per unit p, for p the ``quantity`` (``"youngs_modulus"`` Pa or
    ``"poisson_ratio"``) shared by the elements of ``regions`` (region labels), at the current
    positions: the elastic part of the equilibrium's parameter derivative (module docstring)."""
    regions = tuple(int(r) for r in regions)
    missing = [r for r in regions if r not in body.materials]
    if missing:
        raise ValueError(f"the body has no region(s) {missing}; its regions are {sorted(body.materials)}")
    mats = [body.materials[r] for r in regions]
    dmu, dlam = lame_force_derivatives(body)
    mask = np.isin(body.mesh.regions, regions)
    mu, lam = body.element.shear_moduli, body.element.lame_lambdas
    if quantity == "youngs_modulus":
        E = np.array([m.youngs_modulus for m in mats])
        if not np.allclose(E, E[0], rtol=1e-12):
            raise ValueError(f"regions {regions} share one Young's modulus parameter but hold {E.tolist()} Pa")
        a, b = mu / E[0], lam / E[0]
    elif quantity == "poisson_ratio":
        nu = np.array([m.poisson_ratio for m in mats])
        if not np.allclose(nu, nu[0], rtol=1e-12):
            raise ValueError(f"regions {regions} share one Poisson ratio parameter but hold {nu.tolist()}")
        nu = nu[0]
        E = np.array([body.materials[int(r)].youngs_modulus for r in body.mesh.regions])
        a = -mu / (1.0 + nu)
        b = E * (1.0 + 2.0 * nu * nu) / ((1.0 + nu) * (1.0 - 2.0 * nu)) ** 2
    else:
        raise ValueError(f"unknown material quantity {quantity!r}; expected 'youngs_modulus' or 'poisson_ratio'")
    per_element = a[:, None, None] * dmu + b[:, None, None] * dlam
    return scatter(body, per_element, mask)


def density_force_derivative(scene, regions) -> np.ndarray:
    """∂(residual)/∂ρ (3 n,) N per kg/m³ of the density shared by ``regions``: only gravity
    depends on it in a static equilibrium. Gravity's energy is −Σ_v m_v g·x_v with body-force
    weights m_v = ∫ ρ N_v dV, linear in each element's ρ, so its gradient −m_v g has the
    derivative −(∫_{regions} N_v dV) g: the element's own weights at unit density there, zero
    elsewhere (linear tets: V_e/4 per vertex; quadratic: their consistent weights)."""
    from ..forces import Gravity
    body = scene.body
    regions = tuple(int(r) for r in regions)
    missing = [r for r in regions if r not in body.materials]
    if missing:
        raise ValueError(f"the body has no region(s) {missing}; its regions are {sorted(body.materials)}")
    mask = np.isin(body.mesh.regions, regions)
    element = body.element
    saved = element.density
    try:
        element.density = mask.astype(float)
        unit_weights = element.body_force_masses()          # ∫_{regions} N_v dV, m³
    finally:
        element.density = saved
    g = np.zeros(3)
    for term in scene.energy_terms():
        if isinstance(term, Gravity):
            g += term.acceleration
    return -(unit_weights[:, None] * g[None, :]).ravel()
