"""Parameter sensitivities of a static equilibrium as a calibration takes them (its
MaterialParameter's ∂g/∂p from softsim.sensitivity.material_gradient, d(markers)/dp from
softsim.sensitivity.equilibrium_kkt): ∂g/∂p against the kernels' forces, d(markers)/dp by the
implicit function theorem against central finite differences of the full nonlinear solve."""
import numpy as np
import pytest

from softsim import FixedBox, Material, Scene, SoftBody, box_mesh
from softsim.actuators import Cable
from softsim.calibration import MaterialParameter, set_parameters
from softsim.sensitivity import density_gradient, equilibrium_kkt, keep_last_factorization
from softsim.sensitivity.material import lame_gradients
from softsim.embedding import EmbeddedPoints
from softsim.forces import PointLoad
from softsim.mesh.tetmesh import TetMesh

L, W = 0.06, 0.012


def two_region_beam(model="stable_neo_hookean"):
    mesh = box_mesh(hi=(L, W, W), divisions=(6, 2, 2))
    centres = mesh.vertices[mesh.tets].mean(axis=1)
    mesh = TetMesh(mesh.vertices, mesh.tets, regions=(centres[:, 0] > L / 2).astype(np.int32))
    body = SoftBody(mesh, {0: Material(300e3, 0.42, model=model), 1: Material(120e3, 0.45, model=model)})
    scene = Scene(body, tolerance=1e-10)
    scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, W + 1e-3, W + 1e-3), name="clamp"))
    keep_last_factorization(scene)     # as the calibration's model: sensitivities reuse it, refined
    return scene


PARAMETERS = [MaterialParameter("root.E", (0,), "youngs_modulus"), MaterialParameter("tip.E", (1,), "youngs_modulus"),
              MaterialParameter("root.nu", (0,), "poisson_ratio"), MaterialParameter("tip.nu", (1,), "poisson_ratio")]


def markers(scene):
    pts = np.array([[L, W / 2, W / 2], [0.75 * L, W, W / 2], [0.5 * L, W / 2, W], [0.3 * L, 0.0, 0.0]])
    return EmbeddedPoints(scene.body.mesh, pts, what="marker")


def loaded(case, model="stable_neo_hookean"):
    scene = two_region_beam(model)
    if case == "point load":
        tip = np.flatnonzero(np.isclose(scene.body.mesh.vertices[:, 0], L))
        scene.add(PointLoad(tip, np.array([0.0, 0.0, -0.4]) / len(tip)))
    else:
        cable = scene.add(Cable(np.array([[L - 2e-3, W / 2, 2e-3], [2e-3, W / 2, 2e-3]]), name="cable"))
        cable.set_shortening(2e-3) if case == "cable stroke" else cable.set_tension(0.5)
    return scene


def marker_positions(scene, params, values):
    set_parameters(scene.body, params, values)
    scene.solve_static()
    return markers(scene).positions(scene.body.positions).ravel()


@pytest.mark.parametrize("model", ["stable_neo_hookean", "corotational"])
def test_force_derivatives_reassemble_the_elastic_force(model):
    """Both models are linear in (μ, λ): Σ_regions μ ∂g/∂μ + λ ∂g/∂λ is the kernels' elastic gradient."""
    scene = loaded("cable tension", model)
    scene.solve_static()
    body = scene.body
    g = 0.0
    for region, material in body.materials.items():
        g_mu, g_lam = lame_gradients(body, region)
        g = g + material.shear_modulus * g_mu + material.lame_lambda * g_lam
    ref = body.elastic_gradient().ravel()
    assert np.abs(ref).max() > 0.1
    assert np.allclose(g, ref, rtol=0, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize("model", ["stable_neo_hookean", "corotational"])
def test_force_derivative_matches_finite_difference_of_the_kernels(model):
    scene = loaded("cable tension", model)
    scene.solve_static()
    body = scene.body
    for p in PARAMETERS:
        v = p.value(body)
        analytic = p.force_derivative(body)
        h = 1e-6 * v
        set_parameters(body, [p], [v + h])
        plus = body.elastic_gradient().ravel()
        set_parameters(body, [p], [v - h])
        minus = body.elastic_gradient().ravel()
        set_parameters(body, [p], [v])
        fd = (plus - minus) / (2 * h)
        assert np.abs(analytic - fd).max() <= 1e-6 * np.abs(fd).max(), p.name


@pytest.mark.parametrize("case", ["point load", "cable tension", "cable stroke"])
def test_marker_sensitivities_match_central_differences_of_the_solve(case):
    """d(markers)/dp by the IFT (one factorisation) equals central differences of the full solve,
    for every E and ν, with a fixed region and a cable as a force or as a stroke (a KKT row)."""
    scene = loaded(case)
    scene.solve_static()
    values = np.array([p.value(scene.body) for p in PARAMETERS])
    sens = equilibrium_kkt(scene)
    assert len(sens.constraints) == (1 if case == "cable stroke" else 0)
    dx, _ = sens.solve(np.column_stack([p.force_derivative(scene.body) for p in PARAMETERS]))
    G = markers(scene).jacobian()
    analytic = G @ dx
    start = scene.state()
    for k, p in enumerate(PARAMETERS):
        h = 1e-4 * values[k]
        up, down = values.copy(), values.copy()
        up[k] += h
        down[k] -= h
        scene.set_state(start)
        plus = marker_positions(scene, PARAMETERS, up)
        scene.set_state(start)
        minus = marker_positions(scene, PARAMETERS, down)
        fd = (plus - minus) / (2 * h)
        scale = np.abs(fd).max()
        assert scale > 0
        assert np.abs(analytic[:, k] - fd).max() <= 2e-5 * scale, (p.name, analytic[:, k], fd)
    set_parameters(scene.body, PARAMETERS, values)


def test_adjoint_equals_forward_sensitivity():
    scene = loaded("cable stroke")
    scene.solve_static()
    sens = equilibrium_kkt(scene)
    b = np.column_stack([p.force_derivative(scene.body) for p in PARAMETERS])
    G = markers(scene).jacobian()
    dx, _ = sens.solve(b)
    lam_x, lam_T = sens.adjoint(G)
    assert np.allclose(-(lam_x.T @ b), G @ dx, rtol=1e-9, atol=1e-12 * np.abs(G @ dx).max())


def test_set_materials_changes_the_solution_and_refuses_density():
    scene = loaded("cable tension")
    scene.solve_static()
    before = scene.body.positions
    set_parameters(scene.body, PARAMETERS[:1], [600e3])
    scene.solve_static()
    assert np.abs(scene.body.positions - before).max() > 1e-5
    from dataclasses import replace
    with pytest.raises(ValueError, match="density"):
        scene.body.set_materials({0: replace(scene.body.materials[0], density=2000.0)})


def test_density_sensitivity_under_gravity_matches_central_differences():
    """dx/dρ of one region under gravity (the only static load that depends on ρ), by the IFT,
    against central differences of solves of scenes built with ρ ± h."""
    def solved(rho_tip):
        mesh = two_region_beam().body.mesh
        body = SoftBody(mesh, {0: Material(300e3, 0.42), 1: Material(120e3, 0.45, density=rho_tip)})
        scene = Scene(body, gravity=(0.0, -3.0, -9.81), tolerance=1e-11)
        scene.add(FixedBox((-1e-3, -1e-3, -1e-3), (1e-3, W + 1e-3, W + 1e-3), name="clamp"))
        scene.solve_static()
        return scene

    rho, h = 1070.0, 1.0
    scene = solved(rho)
    assert np.abs(scene.displacements).max() > 1e-4          # a real sag
    dx, _ = equilibrium_kkt(scene, reuse=False).solve(density_gradient(scene, (1,)))
    fd = (solved(rho + h).body.positions - solved(rho - h).body.positions).ravel() / (2 * h)
    assert np.abs(dx - fd).max() <= 1e-5 * np.abs(fd).max()
    with pytest.raises(ValueError, match="no region"):
        density_gradient(scene, (5,))
