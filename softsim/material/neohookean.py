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
import taichi as ti

from .tensor import cofactor, det_hessian_add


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
