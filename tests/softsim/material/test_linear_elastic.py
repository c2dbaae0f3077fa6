"""The small-strain linear elastic model (SOFA's TetrahedronFEMForceField, method="small")."""
import numpy as np
import pytest

from softsim import FixedBox, Material, Scene, SoftBody, SymmetryPlane
from softsim.mesh import box_mesh

E, NU = 3e5, 0.35


def test_uniaxial_stretch_is_the_exact_linear_solution_in_one_newton_step():
    """A bar on three symmetry planes, its end face pulled by δ along x: uniform strain
    ε_xx = δ/L, ε_yy = ε_zz = −ν δ/L at every vertex (a patch test, exact for linear tets), reached
    by one Newton iteration (the problem is quadratic)."""
    L, W, H, delta = 0.04, 0.01, 0.012, 0.004    # 10 % strain: large for the model, exact anyway
    mesh = box_mesh((0, 0, 0), (L, W, H), (4, 2, 2))
    scene = Scene(SoftBody(mesh, Material(E, NU, model="linear_elastic")))
    for axis in range(3):
        scene.add(SymmetryPlane(axis, 0.0))
    end = scene.add(FixedBox((L - 1e-9, -1, -1), (L + 1e-9, 1, 1), axes="x", name="pulled end"))
    end.set_targets(end.targets + [delta, 0.0, 0.0])
    result = scene.solve_static("uniaxial: ")
    assert result.converged and result.iterations <= 2
    X, x = mesh.vertices, scene.body.positions
    exact = X * np.array([1 + delta / L, 1 - NU * delta / L, 1 - NU * delta / L])
    np.testing.assert_allclose(x, exact, atol=1e-12)


def test_a_rigid_rotation_strains_the_small_strain_model_but_not_the_others():
    """The documented limitation: Ψ(R) = μ ‖ε‖² + λ/2 (tr ε)² with ε = sym(R) − I ≠ 0."""
    mesh = box_mesh((0, 0, 0), (0.01, 0.01, 0.01), (1, 1, 1))
    c, s = np.cos(0.5), np.sin(0.5)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    energies = {}
    for model in ("linear_elastic", "corotational", "stable_neo_hookean"):
        scene = Scene(SoftBody(mesh, Material(E, NU, model=model)))
        energies[model] = scene.elastic_term.energy(mesh.vertices @ R.T)
    assert energies["corotational"] == pytest.approx(0.0, abs=1e-15)
    assert energies["stable_neo_hookean"] == pytest.approx(0.0, abs=1e-12)
    mu, lam = Material(E, NU).shear_modulus, Material(E, NU).lame_lambda
    eps = 0.5 * (R + R.T) - np.eye(3)
    expected = (mu * np.sum(eps * eps) + 0.5 * lam * np.trace(eps) ** 2) * 1e-6   # volume 1e-6 m³
    assert energies["linear_elastic"] == pytest.approx(expected, rel=1e-9)
