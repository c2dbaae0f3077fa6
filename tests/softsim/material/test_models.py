"""Constitutive models: P = ∂Ψ/∂F and ∂P/∂F match finite differences; the rest state is free of
stress and energy; Ψ is frame-indifferent and P rotates with the frame."""
import numpy as np
import pytest

from softsim.material import Material

from _material_helpers import random_deformation_gradients, random_rotations

MAT = Material(youngs_modulus=1e5, poisson_ratio=0.45)
MU, LAM = MAT.shear_modulus, MAT.lame_lambda


def gradients_for(model_name, rng):
    F = random_deformation_gradients(rng, 6)
    if model_name == "stable_neo_hookean":  # must also be smooth and finite for inverted elements
        inverted = F[0] @ np.diag([-1.0, 1.0, 1.0])
        near_flat = F[1] @ np.diag([1.0, 1.0, 1e-3])
        F = np.concatenate([F, [inverted, near_flat]])
        assert np.linalg.det(F[-2]) < 0
    return F


def test_first_piola_is_energy_gradient(model_name, evaluate):
    rng = np.random.default_rng(1)
    F = gradients_for(model_name, rng)
    _, P, _ = evaluate(F, MU, LAM)
    h = 1e-6
    P_fd = np.zeros_like(P)
    for i in range(3):
        for j in range(3):
            E = np.zeros((3, 3))
            E[i, j] = h
            P_fd[:, i, j] = (evaluate(F + E, MU, LAM)[0] - evaluate(F - E, MU, LAM)[0]) / (2 * h)
    rel = np.linalg.norm(P_fd - P, axis=(1, 2)) / np.linalg.norm(P, axis=(1, 2))
    assert rel.max() < 1e-6, rel


def test_stress_derivative_is_piola_jacobian(model_name, evaluate):
    rng = np.random.default_rng(2)
    F = gradients_for(model_name, rng)
    _, _, D = evaluate(F, MU, LAM)
    h = 1e-6
    D_fd = np.zeros_like(D)
    for b in range(9):
        E = np.zeros(9)
        E[b] = h
        E = E.reshape(3, 3)
        dP = evaluate(F + E, MU, LAM)[1] - evaluate(F - E, MU, LAM)[1]
        D_fd[:, :, b] = dP.reshape(len(F), 9) / (2 * h)
    rel = np.linalg.norm(D_fd - D, axis=(1, 2)) / np.linalg.norm(D, axis=(1, 2))
    assert rel.max() < 1e-6, rel
    assert np.allclose(D, np.transpose(D, (0, 2, 1)), rtol=0, atol=1e-9 * np.abs(D).max())


def _skip_small_strain(model_name):
    from softsim.material import get_model

    if not getattr(get_model(model_name), "frame_indifferent", True):
        pytest.skip(f"{model_name} is small strain, not frame indifferent (test_linear_elastic.py pins what "
                    "a rotation does to it)")


def test_rest_state_is_free_of_stress_and_energy(model_name, evaluate):
    psi, P, D = evaluate(np.eye(3)[None], MU, LAM)
    assert abs(psi[0]) < 1e-12 * MU
    assert np.abs(P).max() < 1e-12 * MU
    # and the small-strain stiffness is that of linear elasticity: D = 2μ sym + λ I⊗I
    sym = 0.5 * (np.eye(9) + np.eye(9).reshape(3, 3, 3, 3).transpose(0, 1, 3, 2).reshape(9, 9))
    linear = 2 * MU * sym + LAM * np.outer(np.eye(3).ravel(), np.eye(3).ravel())
    # Rotational directions (skew E) are stress free to first order only in the symmetric part.
    E = np.random.default_rng(3).standard_normal(9)
    E = 0.5 * (E.reshape(3, 3) + E.reshape(3, 3).T).ravel()
    assert np.allclose(D[0] @ E, linear @ E, rtol=1e-10, atol=1e-10 * MU)


def test_energy_is_frame_indifferent_and_stress_rotates(model_name, evaluate):
    _skip_small_strain(model_name)
    rng = np.random.default_rng(4)
    F = random_deformation_gradients(rng, 5)
    Q = random_rotations(rng, 5)
    psi, P, _ = evaluate(F, MU, LAM)
    psi_q, P_q, _ = evaluate(Q @ F, MU, LAM)
    assert np.allclose(psi_q, psi, rtol=1e-10)
    assert np.allclose(P_q, Q @ P, rtol=0, atol=1e-10 * np.abs(P).max())
    assert np.abs(psi).min() > 0  # the deformations are not rigid: the checks compare non-zero values


def test_rigid_rotation_is_free_of_stress_and_energy(model_name, evaluate):
    _skip_small_strain(model_name)
    Q = random_rotations(np.random.default_rng(5), 4)
    psi, P, _ = evaluate(Q, MU, LAM)
    assert np.abs(psi).max() < 1e-10 * MU
    assert np.abs(P).max() < 1e-10 * MU


def test_stable_neo_hookean_resists_inversion():
    from _material_helpers import model_evaluator
    evaluate = model_evaluator("stable_neo_hookean")
    F = np.stack([np.diag([1.0, 1.0, s]) for s in (0.5, 0.0, -0.5)])
    psi, P, D = evaluate(F, MU, LAM)
    assert np.all(np.isfinite(psi)) and np.all(np.isfinite(P)) and np.all(np.isfinite(D))
    assert psi[0] < psi[1] < psi[2]          # more energy the further it is squashed through zero
    assert np.all(P[:, 2, 2] < 0)            # the stress pushes the element back open
