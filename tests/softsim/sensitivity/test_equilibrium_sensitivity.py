"""equilibrium_sensitivity: the implicit-function-theorem derivatives of a static equilibrium equal
central finite differences of re-solves, for every input kind (cable tension and shortening, cavity
pressure and volume growth, Young's modulus and Poisson's ratio per region), with floor contact off,
on, and with (lagged) friction; the reused factorisation gives the fresh one's answer."""
import numpy as np
import pytest

from _sensitivity_scenes import Resolver, central_difference, hollow_beam, set_region_material
from softsim.errors import SolverDivergedError
from softsim.sensitivity import (ActuatorInput, MaterialInput, PointsOutput, equilibrium_sensitivity,
                                 keep_last_factorization)

FD_RTOL = 2e-5   # of each output block's largest entry (over every input)
ACTUATOR_STEPS = {("cable", "force"): 2e-3, ("cable", "stroke"): 2e-6, ("cavity", "force"): 5.0,
                  ("cavity", "stroke"): 1e-9}


@pytest.fixture(scope="module", params=["free", "floor", "floor+friction"])
def beam(request):
    """The hollow beam solved at 1.5 kPa and 0.6 mm (the start), then at 1.6 kPa and 0.65 mm (the
    equilibrium under test, one solve from the start: friction slips by that solve)."""
    contact = request.param != "free"
    scene, cable, cavity, tip, floor = hollow_beam(contact=contact, friction=request.param == "floor+friction")
    keep_last_factorization(scene)
    cavity.set_pressure(1.5e3)
    cable.set_shortening(0.6e-3)
    scene.solve_static()
    resolver = Resolver(scene, [cable, cavity])
    resolver.settle({cable: ("stroke", 0.65e-3), cavity: ("force", 1.6e3)})
    if contact:   # the floor carries part of the load at this state
        assert floor.total_force(scene.body.positions)[2] > 1e-3
    assert cable.tension > 0
    return request.param, scene, cable, cavity, tip, resolver


def _outputs(cable, cavity, tip):
    return [tip, (cable, "force"), (cable, "stroke"), (cavity, "force"), (cavity, "stroke")]


def _sensitivity(resolver, modes, inputs, outputs):
    resolver.at(modes)
    return equilibrium_sensitivity(resolver.scene, inputs, [PointsOutput(outputs[0]), *outputs[1:]])


def _assert_column_matches(S, j, fd, what, atol=0.0):
    col = S.jacobian[:, j]
    assert np.all(np.isfinite(col)), what
    for sl in S.rows.values():
        scale = max(np.abs(fd[sl]).max(), np.abs(S.jacobian[sl]).max())   # the block over every input
        if scale > 0:
            assert np.abs(col[sl] - fd[sl]).max() <= FD_RTOL * scale + atol, (what, S.row_labels[sl], col[sl], fd[sl])


@pytest.mark.parametrize("kinds", [("stroke", "force"), ("force", "stroke"), ("force", "force"),
                                   ("stroke", "stroke")])
def test_actuator_derivatives_match_central_differences(beam, kinds):
    case, scene, cable, cavity, tip, resolver = beam
    modes = {cable: kinds[0], cavity: kinds[1]}
    inputs = [ActuatorInput(cable, kinds[0]), ActuatorInput(cavity, kinds[1])]
    outputs = _outputs(cable, cavity, tip)
    S = _sensitivity(resolver, modes, inputs, outputs)
    assert S.residual < 1e-8
    for j, item in enumerate(inputs):
        a = item.actuator
        fd = central_difference(resolver, modes, outputs, a, resolver.values[a][item.kind],
                                ACTUATOR_STEPS[(a.name, item.kind)])
        _assert_column_matches(S, j, fd, f"{case}: d/d {item.label}")


@pytest.mark.parametrize("region,parameter,step", [(0, "youngs_modulus", 10.0), (1, "youngs_modulus", 20.0),
                                                   (0, "poisson_ratio", 1e-5), (1, "poisson_ratio", 1e-5)])
def test_material_derivatives_match_central_differences(beam, region, parameter, step):
    case, scene, cable, cavity, tip, resolver = beam
    modes = {cable: "stroke", cavity: "force"}
    outputs = _outputs(cable, cavity, tip)
    S = _sensitivity(resolver, modes, [MaterialInput(region, parameter)], outputs)
    body = scene.body
    fd = central_difference(resolver, modes, outputs, value=getattr(body.materials[region], parameter), h=step,
                            set_parameter=lambda v: set_region_material(body, region, **{parameter: v}, scene=scene))
    # atol: the held cable's shortening does not move (0 to round-off in both)
    _assert_column_matches(S, 0, fd, f"{case}: d/d {parameter} of region {region}", atol=1e-12)


def test_reused_factorisation_gives_the_fresh_answer(beam):
    case, scene, cable, cavity, tip, resolver = beam
    resolver.at({cable: "stroke", cavity: "force"})
    inputs = [(cable, "stroke"), (cavity, "force"), (0, "youngs_modulus")]
    reused = equilibrium_sensitivity(scene, inputs, [tip, (cable, "force")])
    fresh = equilibrium_sensitivity(scene, inputs, [tip, (cable, "force")], reuse=False)
    assert reused.how == "reused" and fresh.how == "fresh"
    scale = np.abs(fresh.jacobian).max(axis=0)
    assert np.all(np.abs(reused.jacobian - fresh.jacobian).max(axis=0) <= 1e-9 * scale)


@pytest.mark.parametrize("modes", [{"cable": "stroke", "cavity": "force"}, {"cable": "force", "cavity": "stroke"}])
def test_adjoint_mode_gives_the_forward_jacobian(beam, modes):
    """mode="adjoint" (one solve per output row) gives the forward Jacobian for every input kind
    (held and driven actuators, material) and every output kind (points, forces, strokes)."""
    case, scene, cable, cavity, tip, resolver = beam
    resolver.at({cable: modes["cable"], cavity: modes["cavity"]})
    inputs = [(cable, modes["cable"]), (cavity, "stroke" if modes["cavity"] == "force" else "force"),
              (0, "youngs_modulus"), (1, "poisson_ratio")]
    outputs = _outputs(cable, cavity, tip)
    forward = equilibrium_sensitivity(scene, inputs, outputs, reuse=False)
    adjoint = equilibrium_sensitivity(scene, inputs, outputs, reuse=False, mode="adjoint")
    assert forward.row_labels == adjoint.row_labels and adjoint.positions_jacobian is None
    for sl in forward.rows.values():
        scale = np.abs(forward.jacobian[sl]).max()
        assert scale > 0 and np.abs(adjoint.jacobian[sl] - forward.jacobian[sl]).max() <= 1e-9 * scale
    with pytest.raises(ValueError, match="needs mode='forward'"):
        equilibrium_sensitivity(scene, inputs, outputs, full=True, mode="adjoint")


def test_maxwell_reciprocity_of_the_stroke_force_cross_terms(beam):
    """The mixed block of one potential's KKT system is symmetric: ∂T_cable/∂p_cavity = −∂ΔV/∂δ
    (the pressure's sign σ = −1 against the tension's σ = +1)."""
    case, scene, cable, cavity, tip, resolver = beam
    resolver.at({cable: "stroke", cavity: "force"})
    S = equilibrium_sensitivity(scene, [(cable, "stroke"), (cavity, "force")], [(cable, "force"), (cavity, "stroke")])
    dT_dp, dV_dd = S.jacobian[0, 1], S.jacobian[1, 0]
    assert dT_dp != 0 and abs(dT_dp + dV_dd) <= 1e-9 * abs(dT_dp)


def test_an_unsolved_state_is_refused_with_a_clear_error():
    scene, cable, cavity, tip, _ = hollow_beam()
    scene.solve_static()
    cavity.set_pressure(3e3)      # changed, not solved
    with pytest.raises(SolverDivergedError, match="not at a solved equilibrium"):
        equilibrium_sensitivity(scene, [(cavity, "force")], [tip])


def test_bad_inputs_are_named():
    scene, cable, cavity, tip, _ = hollow_beam()
    scene.solve_static()
    with pytest.raises(ValueError, match="twice"):
        equilibrium_sensitivity(scene, [(cable, "force"), (cable, "stroke")], [tip])
    with pytest.raises(ValueError, match="kind must be"):
        equilibrium_sensitivity(scene, [(cable, "length")], [tip])
    with pytest.raises(ValueError, match="region 7"):
        equilibrium_sensitivity(scene, [(7, "youngs_modulus")], [tip])
