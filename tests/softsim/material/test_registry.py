"""The material registry: every model declares every capability flag, a model registered from
outside (here a toy small-strain linear-elastic model) is usable by SoftBody through its declared
capabilities, and a model that lacks a function or a flag is refused with a clear error."""
import types

import numpy as np
import pytest
import taichi as ti

from softsim.body import SoftBody
from softsim.errors import InvertedElementError
from softsim.material import CAPABILITIES, MODELS, Material, capabilities, register_model, unregister_model
from softsim.material.registry import FUNCTIONS
from softsim.mesh import box_mesh


@ti.func
def _strain(F):
    return 0.5 * (F + F.transpose()) - ti.Matrix.identity(float, 3)


@ti.func
def _energy_density(F, mu, lam):
    eps = _strain(F)
    return mu * eps.norm_sqr() + 0.5 * lam * eps.trace() ** 2


@ti.func
def _first_piola(F, mu, lam):
    eps = _strain(F)
    return 2.0 * mu * eps + lam * eps.trace() * ti.Matrix.identity(float, 3)


@ti.func
def _stress_derivative(F, mu, lam):
    D = ti.Matrix.zero(float, 9, 9)
    for i, j in ti.static(ti.ndrange(3, 3)):
        D[3 * i + j, 3 * i + j] += mu
        D[3 * i + j, 3 * j + i] += mu
    for i, k in ti.static(ti.ndrange(3, 3)):
        D[4 * i, 4 * k] += lam
    return D


def toy_linear_model(**overrides):
    """Small-strain linear elasticity Ψ = μ ε:ε + λ/2 tr(ε)², ε = sym(F) − I."""
    attrs = dict(energy_density=_energy_density, first_piola=_first_piola, stress_derivative=_stress_derivative,
                 supports_inversion=True, has_analytic_eigensystem=False)
    attrs.update(overrides)
    return types.SimpleNamespace(**{k: v for k, v in attrs.items() if v is not None})


@pytest.fixture
def toy():
    register_model("toy_linear", toy_linear_model())
    yield "toy_linear"
    unregister_model("toy_linear")


def test_every_registered_model_declares_every_capability_flag():
    assert {"stable_neo_hookean", "corotational"} <= set(MODELS)
    for name, model in MODELS.items():
        flags = capabilities(name)
        assert set(flags) == set(CAPABILITIES) and all(isinstance(v, bool) for v in flags.values()), name
        assert all(callable(getattr(model, f)) for f in FUNCTIONS), name
        if model.has_analytic_eigensystem:
            assert callable(model.indefinite_elements), name


def test_shipped_models_declare_what_they_can_do():
    assert capabilities("stable_neo_hookean") == {"supports_inversion": True, "has_analytic_eigensystem": True}
    assert capabilities("corotational") == {"supports_inversion": False, "has_analytic_eigensystem": False}


def test_a_registered_toy_model_is_usable_by_softbody(toy):
    mesh = box_mesh(hi=(0.02, 0.01, 0.01), divisions=(2, 1, 1))
    E, nu = 1e5, 0.3
    body = SoftBody(mesh, Material(E, nu, model=toy))
    ref = SoftBody(mesh, Material(E, nu))  # stable neo-Hookean: linear elasticity at rest
    assert body.allows_inversion and body.model_name == toy
    # the same rest stiffness as any model consistent with linear elasticity (E, ν)
    K, K_ref = body.rest_element_hessians(), ref.rest_element_hessians()
    assert np.allclose(K, K_ref, rtol=0, atol=1e-10 * np.abs(K_ref).max())
    # a uniform strain stores V (μ ε:ε + λ/2 tr²ε), in J
    G = np.array([[1e-3, 2e-4, 0.0], [0.0, -5e-4, 1e-4], [3e-4, 0.0, 2e-4]])
    body.displacements = mesh.vertices @ G.T
    eps = 0.5 * (G + G.T)
    mu, lam = body.materials[0].shear_modulus, body.materials[0].lame_lambda
    expected = mesh.volumes().sum() * (mu * np.sum(eps * eps) + 0.5 * lam * np.trace(eps) ** 2)
    assert body.elastic_energy() == pytest.approx(expected, rel=1e-12)
    # no analytic eigen-system declared: the SPD projection decomposes every element
    body.element_hessians()
    body.projected_element_hessians()
    assert body.last_projection_count == body.n_tets
    # inversion declared supported: an inverted element is not an error
    x = mesh.vertices.copy()
    x[:, 0] *= -1.0
    body.positions = x
    body.check_elements()


def test_a_model_that_does_not_support_inversion_is_checked(toy):
    register_model("toy_no_inversion", toy_linear_model(supports_inversion=False))
    try:
        mesh = box_mesh(divisions=(1, 1, 1))
        body = SoftBody(mesh, Material(1e5, 0.3, model="toy_no_inversion"))
        x = mesh.vertices.copy()
        x[:, 0] *= -1.0
        body.positions = x
        with pytest.raises(InvertedElementError, match="toy_no_inversion model cannot handle inversion"):
            body.check_elements()
    finally:
        unregister_model("toy_no_inversion")


@pytest.mark.parametrize("missing, message", [
    ("supports_inversion", "does not declare the capability flag.*supports_inversion"),
    ("has_analytic_eigensystem", "does not declare the capability flag.*has_analytic_eigensystem"),
    ("stress_derivative", "lacks the function.*stress_derivative"),
])
def test_a_model_lacking_a_function_or_a_flag_is_refused(missing, message):
    with pytest.raises(ValueError, match=message):
        register_model("toy_incomplete", toy_linear_model(**{missing: None}))
    assert "toy_incomplete" not in MODELS


def test_a_flag_must_be_a_bool_and_an_analytic_eigensystem_needs_its_function():
    with pytest.raises(ValueError, match="capability flag.*supports_inversion"):
        register_model("toy_bad", toy_linear_model(supports_inversion="yes"))
    with pytest.raises(ValueError, match="indefinite_elements"):
        register_model("toy_bad", toy_linear_model(has_analytic_eigensystem=True))
    assert "toy_bad" not in MODELS


def test_names_are_unique_and_unknown_models_are_named(toy):
    with pytest.raises(ValueError, match="already registered"):
        register_model(toy, toy_linear_model())
    with pytest.raises(ValueError, match=r"unknown material model 'mooney'; expected one of \["):
        Material(1e5, 0.3, model="mooney")


def test_old_import_paths_keep_working():
    from softsim.material import MODELS as old
    from softsim.material.registry import MODELS as new
    assert old is new and Material(1e5).model == "stable_neo_hookean"
