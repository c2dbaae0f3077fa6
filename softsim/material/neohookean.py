"""Stable neo-Hookean model (Smith, de Goes, Kim 2018, "Stable Neo-Hookean Flesh Simulation").

    Ψ(F) = μ/2 (I_C − 3) + λ'/2 (J − α)² − μ²/(2λ'),   I_C = tr(FᵀF),  J = det F,
    λ' = λ + μ,  α = 1 + μ/λ'

The reparametrisation λ' = λ + μ makes the model coincide with linear elasticity (E, ν) at small
strain, α makes the rest state stress free and the constant makes Ψ(I) = 0. There is no log J, so Ψ, P and ∂P/∂F stay
finite for inverted elements (J ≤ 0).

    P = μ F + λ' (J − α) ∂J/∂F,        ∂J/∂F = cof F
    ∂P/∂F = μ 𝕀 + λ' g gᵀ + λ' (J − α) ∂²J/∂F²,   g = vec(cof F)

Matrices are flattened row-major: index 3 i + j for F_ij.
"""
import numpy as np
import taichi as ti

from .tensor import cofactor, det_hessian_add

#: Capabilities (see :mod:`softsim.material.registry`): finite for inverted elements, and the
#: eigen-system of ∂P/∂F is known in closed form (:func:`indefinite_elements`).
supports_inversion = True
has_analytic_eigensystem = True


@ti.func
def energy_density(F, mu, lam):
    lp = lam + mu
    alpha = 1.0 + mu / lp
    ic = (F.transpose() @ F).trace()
    J = F.determinant()
    return 0.5 * mu * (ic - 3.0) + 0.5 * lp * (J - alpha) ** 2 - 0.5 * mu * mu / lp


@ti.func
def first_piola(F, mu, lam):
    lp = lam + mu
    alpha = 1.0 + mu / lp
    J = F.determinant()
    return mu * F + lp * (J - alpha) * cofactor(F)


@ti.func
def stress_derivative(F, mu, lam):
    """∂P/∂F as a 9×9 matrix (row-major flattening)."""
    lp = lam + mu
    alpha = 1.0 + mu / lp
    J = F.determinant()
    C = cofactor(F)
    D = ti.Matrix.zero(float, 9, 9)
    for a in ti.static(range(9)):
        D[a, a] += mu
        for b in ti.static(range(9)):
            D[a, b] += lp * C[a // 3, a % 3] * C[b // 3, b % 3]
    D = det_hessian_add(D, F, lp * (J - alpha))
    return D


def indefinite_elements(F, mu, lam):
    """Which elements have an indefinite ∂P/∂F, from its closed-form eigen-system (NumPy).

    With s = λ'(J − α) and singular values σ of F, ∂P/∂F has the six twist/flip eigenvalues
    μ ± s σ_i and three scaling eigenvalues, those of the 3×3 matrix
    A_ij = μ δ_ij + λ' ∏_{k≠i} σ_k ∏_{k≠j} σ_k + s σ_k (i ≠ j, k the third index)
    (Smith et al. 2018, checked against a dense eigen-decomposition in the tests).

    Parameters
    ----------
    F : (m, 3, 3) array
        Deformation gradients.
    mu, lam : (m,) arrays
        Lamé parameters μ, λ of each element, Pa.

    Returns
    -------
    (m,) bool array
        True where an eigenvalue is negative.
    """
    sig = np.linalg.svd(F, compute_uv=False)  # (m, 3)
    J = np.linalg.det(F)
    sig[:, 2] *= np.sign(J)  # rotation-variant SVD: the sign of J sits on the last value
    lp = lam + mu
    s = lp * (J - (1.0 + mu / lp))
    twist_flip_min = mu - np.abs(s) * np.abs(sig).max(axis=1)
    cof = np.stack([sig[:, 1] * sig[:, 2], sig[:, 0] * sig[:, 2], sig[:, 0] * sig[:, 1]], axis=1)
    A = lp[:, None, None] * cof[:, :, None] * cof[:, None, :]
    A[:, [0, 1, 2], [0, 1, 2]] += mu[:, None]
    for i, j, k in ((0, 1, 2), (0, 2, 1), (1, 2, 0)):
        A[:, i, j] += s * sig[:, k]
        A[:, j, i] += s * sig[:, k]
    scaling_min = np.linalg.eigvalsh(A)[:, 0]
    return np.minimum(twist_flip_min, scaling_min) < 0
