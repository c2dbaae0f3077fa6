"""Corotational linear elasticity (SOFA's TetrahedronFEMForceField, method="polar").

The rotation is the polar one, R of F = R S, as in SOFA's ``method="polar"``; SOFA's
``method="large"`` instead takes the rotation from the element's first edges (a QR-like frame of
its first three nodes), which depends on the vertex order and differs from this model under
shear. Both coincide with linear elasticity for small strain and any rigid rotation.

    Ψ(F) = μ ‖F − R‖² + λ/2 tr(Rᵀ F − I)²,   F = R S (polar decomposition)
    P    = 2 μ (F − R) + λ tr(Rᵀ F − I) R

The exact stress derivative includes the variation of the rotation: for a direction E,
dR = R Ω with axial(Ω) = ω = (tr(S) I − S)⁻¹ axial(Rᵀ E − Eᵀ R) (from RᵀdF − dFᵀR = ΩS + SΩ),
and since tr(Ωᵀ S) = 0,

    dP[E] = 2 μ (E − R Ω) + λ tr(Rᵀ E) R + λ (tr S − 3) R Ω.

The model cannot represent inverted elements (det F ≤ 0): the body raises
``InvertedElementError`` instead.
"""
import taichi as ti

from .tensor import polar_rotation

#: Capabilities (see :mod:`softsim.material.registry`): det F <= 0 has no polar rotation, and
#: there is no closed-form test for an indefinite ∂P/∂F (the SPD projection decomposes every element).
supports_inversion = False
has_analytic_eigensystem = False


@ti.func
def energy_density(F, mu, lam):
    R = polar_rotation(F)
    t = (R.transpose() @ F).trace() - 3.0
    return mu * (F - R).norm_sqr() + 0.5 * lam * t * t


@ti.func
def first_piola(F, mu, lam):
    R = polar_rotation(F)
    t = (R.transpose() @ F).trace() - 3.0
    return 2.0 * mu * (F - R) + lam * t * R


# ε_scp terms of RΩ[r, c] = −Σ_sp R[r, s] ε_scp ω_p, as (s, c, p, sign).
_EPS = tuple((s, c, p, (s - c) * (c - p) * (p - s) // 2) for s in range(3) for c in range(3) for p in range(3)
             if (s - c) * (c - p) * (p - s) != 0)


@ti.func
def stress_derivative(F, mu, lam):
    """∂P/∂F as a 9×9 matrix (row-major flattening), rotation variation included.

    Written as D = 2μ 𝕀 + λ vec(R) vec(R)ᵀ + (λ (tr S − 3) − 2μ) N W, where ω = W vec(E)
    (W = (tr S I − S)⁻¹ M, M vec(E) = axial(RᵀE − EᵀR)) and vec(R Ω) = N ω.
    """
    R = polar_rotation(F)
    S = R.transpose() @ F
    S = 0.5 * (S + S.transpose())
    trS = S.trace()
    Ainv = (trS * ti.Matrix.identity(float, 3) - S).inverse()
    M = ti.Matrix.zero(float, 3, 9)
    for q in ti.static(range(3)):
        M[0, 3 * q + 1] += R[q, 2]
        M[0, 3 * q + 2] -= R[q, 1]
        M[1, 3 * q + 2] += R[q, 0]
        M[1, 3 * q + 0] -= R[q, 2]
        M[2, 3 * q + 0] += R[q, 1]
        M[2, 3 * q + 1] -= R[q, 0]
    W = Ainv @ M
    N = ti.Matrix.zero(float, 9, 3)
    for r in ti.static(range(3)):
        for t in ti.static(_EPS):
            N[3 * r + t[1], t[2]] -= t[3] * R[r, t[0]]
    kappa = lam * (trS - 3.0) - 2.0 * mu
    D = ti.Matrix.zero(float, 9, 9)
    for a in ti.static(range(9)):
        D[a, a] += 2.0 * mu
        for b in ti.static(range(9)):
            D[a, b] += lam * R[a // 3, a % 3] * R[b // 3, b % 3] + kappa * (
                N[a, 0] * W[0, b] + N[a, 1] * W[1, b] + N[a, 2] * W[2, b])
    return D
