"""Small-strain linear elasticity (SOFA's TetrahedronFEMForceField with ``method="small"``; the
textbook model of SfePy, torch-fem and every linear FEM code).

    ε = ½ (F + Fᵀ) − I
    Ψ(F) = μ ε:ε + λ/2 (tr ε)²
    P    = 2 μ ε + λ tr(ε) I
    ∂P/∂F [E] = μ (E + Eᵀ) + λ tr(E) I     (constant: the problem is linear in x)

The model is for comparisons with linear codes and small deformations: it is not invariant under
rotations (a rigid rotation by θ strains it by 1 − cos θ), so a large rotation gives spurious
stress — use ``"corotational"`` or ``"stable_neo_hookean"`` there. Ψ, P and ∂P/∂F are finite for
any F (inverted elements included), and ∂P/∂F is positive semi-definite whenever μ > 0 and
λ + 2μ/3 > 0 (true for every E > 0, −1 < ν < 0.5), so no element needs an SPD projection.
"""
import numpy as np
import taichi as ti

#: Capabilities (see :mod:`softsim.material.registry`): finite for any F; ∂P/∂F is constant and
#: positive semi-definite, so :func:`indefinite_elements` is False everywhere.
supports_inversion = True
has_analytic_eigensystem = True
#: Not a registry capability: says that Ψ(QF) ≠ Ψ(F) for rotations Q (the model tests skip their
#: objectivity checks for it).
frame_indifferent = False


@ti.func
def energy_density(F, mu, lam):
    eps = 0.5 * (F + F.transpose()) - ti.Matrix.identity(float, 3)
    t = eps.trace()
    return mu * eps.norm_sqr() + 0.5 * lam * t * t


@ti.func
def first_piola(F, mu, lam):
    eps = 0.5 * (F + F.transpose()) - ti.Matrix.identity(float, 3)
    return 2.0 * mu * eps + lam * eps.trace() * ti.Matrix.identity(float, 3)


@ti.func
def stress_derivative(F, mu, lam):
    """∂P/∂F as a 9×9 matrix (row-major flattening: index 3 i + j for F_ij), independent of F."""
    D = ti.Matrix.zero(float, 9, 9)
    for i in ti.static(range(3)):
        for j in ti.static(range(3)):
            D[3 * i + j, 3 * i + j] += mu          # μ E_ij
            D[3 * i + j, 3 * j + i] += mu          # μ E_ji
            if ti.static(i == j):
                for k in ti.static(range(3)):
                    D[3 * i + i, 3 * k + k] += lam   # λ tr(E) δ_ij
    return D


def indefinite_elements(F, mu, lam):
    """No element is indefinite (∂P/∂F is constant and positive semi-definite): all False.

    Parameters
    ----------
    F : (m, 3, 3) array
    mu, lam : (m,) arrays, Pa

    Returns
    -------
    (m,) bool array
    """
    return np.zeros(len(F), dtype=bool)
