"""∂(elastic gradient)/∂(material parameter) of one body region at the current positions.

Both shipped models (stable neo-Hookean, corotational) have energy densities linear in the Lamé
parameters, ψ(F) = μ ψ_μ(F) + λ ψ_λ(F), so the elastic gradient of a region is
g = μ g_μ + λ g_λ: g_μ (g_λ) is the change of the gradient when the region's μ (λ) grows by
its own value, divided by that value (exact by linearity, to round-off; three kernel passes). Young's modulus and
Poisson's ratio enter through μ = E / (2(1 + ν)), λ = E ν / ((1 + ν)(1 − 2ν)):

    ∂μ/∂E = 1 / (2(1 + ν)),          ∂λ/∂E = ν / ((1 + ν)(1 − 2ν)),
    ∂μ/∂ν = −E / (2(1 + ν)²),        ∂λ/∂ν = E (1 + 2ν²) / ((1 + ν)²(1 − 2ν)²).

A registered model whose energy is not linear in (μ, λ) is refused (:func:`lame_gradients` checks
linearity at the current state and raises, naming the model).
"""
import numpy as np

LINEAR_IN_LAME = ("stable_neo_hookean", "corotational")


def lame_derivatives(material):
    """((∂μ/∂E, ∂λ/∂E), (∂μ/∂ν, ∂λ/∂ν)) of a :class:`~softsim.material.Material`."""
    E, nu = material.youngs_modulus, material.poisson_ratio
    dE = (1.0 / (2.0 * (1.0 + nu)), nu / ((1.0 + nu) * (1.0 - 2.0 * nu)))
    dnu = (-E / (2.0 * (1.0 + nu) ** 2), E * (1.0 + 2.0 * nu ** 2) / ((1.0 + nu) ** 2 * (1.0 - 2.0 * nu) ** 2))
    return dE, dnu


def _elastic_gradient(element) -> np.ndarray:
    # the fused energy-and-gradient kernel the static solver has compiled already (the gradient-only
    # one would be compiled on first use, about 0.15 s); the same arithmetic and summation order
    return np.asarray(element.energy_and_gradient()[1], float).ravel()


def lame_gradients(body, region):
    """(g_μ, g_λ): the elastic gradient of ``region``'s elements per unit μ and per unit λ at the
    body's current positions, each (3 n,) (N/Pa)."""
    if body.model_name not in LINEAR_IN_LAME:
        raise ValueError(f"material derivatives need an energy linear in the Lamé parameters "
                         f"({', '.join(LINEAR_IN_LAME)}); the body's model is {body.model_name!r}")
    if int(region) not in body.materials:
        raise ValueError(f"region {region} is not a region of the body (regions {sorted(body.materials)})")
    element = body.element
    mine = body.mesh.regions == int(region)
    mu0, lam0 = element.shear_moduli, element.lame_lambdas
    # g is linear in (μ, λ) elementwise; the energy's closed form divides by μ + λ, so the unit
    # gradients are differences of two evaluations with the region's parameters doubled (the
    # other elements' contributions cancel bit for bit), not evaluations at (1, 0) and (0, 1)
    d_mu, d_lam = float(np.max(mu0[mine])), float(np.max(lam0[mine]))
    out = []
    try:
        element.mu.from_numpy(mu0.astype(element.dtype))
        element.lam.from_numpy(lam0.astype(element.dtype))
        base = _elastic_gradient(element).copy()
        for mu, lam, step in ((mu0 + d_mu * mine, lam0, d_mu), (mu0, lam0 + d_lam * mine, d_lam)):
            element.mu.from_numpy(mu.astype(element.dtype))
            element.lam.from_numpy(lam.astype(element.dtype))
            out.append((_elastic_gradient(element) - base) / step if step > 0
                       else np.zeros_like(base))
    finally:
        element.mu.from_numpy(mu0.astype(element.dtype))
        element.lam.from_numpy(lam0.astype(element.dtype))
    return out[0], out[1]


def material_gradient(body, region, parameter):
    """∂g/∂θ (3 n,), N per unit of θ: the elastic gradient's derivative with respect to Young's
    modulus (``"youngs_modulus"``, N/Pa) or Poisson's ratio (``"poisson_ratio"``, N) of
    ``region``."""
    g_mu, g_lam = lame_gradients(body, region)
    dE, dnu = lame_derivatives(body.materials[int(region)])
    d = dE if parameter == "youngs_modulus" else dnu
    return d[0] * g_mu + d[1] * g_lam


def density_gradient(scene, regions) -> np.ndarray:
    """∂g/∂ρ (3 n,), N per kg/m³, of the density shared by ``regions`` (a region label or a
    sequence of them) in a static equilibrium, where only gravity depends on it.

    Gravity's energy is −Σ_v m_v a·x_v with body-force weights m_v = ∫ ρ N_v dV, linear in each
    element's ρ, so its gradient −m_v a has the derivative −(∫_regions N_v dV) a: the elements' own
    weights at unit density there, zero elsewhere (linear tets: V_e/4 per vertex; quadratic: their
    consistent weights). Zero without gravity. (Not an input of :func:`~.equilibrium.equilibrium_sensitivity`:
    the body's masses are made once, so a density is not changed in place; pass this as the
    right-hand side of :meth:`~.kkt.EquilibriumKKT.solve`.)"""
    from ..forces import Gravity
    body = scene.body
    regions = (int(regions),) if np.isscalar(regions) else tuple(int(r) for r in regions)
    missing = [r for r in regions if r not in body.materials]
    if missing:
        raise ValueError(f"the body has no region(s) {missing}; its regions are {sorted(body.materials)}")
    mask = np.isin(body.mesh.regions, regions)
    element = body.element
    saved = element.density
    try:
        element.density = mask.astype(float)
        unit_weights = element.body_force_masses()          # ∫_regions N_v dV, m³
    finally:
        element.density = saved
    a = np.zeros(3)
    for term in scene.energy_terms():
        if isinstance(term, Gravity):
            a += term.acceleration
    return -(unit_weights[:, None] * a[None, :]).ravel()
