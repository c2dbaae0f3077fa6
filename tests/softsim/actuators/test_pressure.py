"""Pressurised cavities: pressure control (the work term) and volume control (the constraint
whose multiplier is the pressure), their equivalence, control and state, combined actuation with
cables in static and dynamic solves, bad input.

The verification against closed forms (Lamé's thick sphere, a neo-Hookean sphere's large
inflation) is in ``test_pressure_verification.py``."""
import doctest

import numpy as np
import pytest

from softsim.actuators import Cable, CavitySurface, PressureCavity
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.errors import ActuationError, MeshError
from softsim.material import Material
from softsim.mesh import TetMesh, box_mesh
from softsim.scene import Scene
from softsim.solver import ImplicitEuler

VOID_LO, VOID_HI = np.array([0.0149, 0.0099, 0.0099]), np.array([0.0301, 0.0201, 0.0201])


def hollow_block(tolerance=1e-10, youngs_modulus=1e5):
    """A 45 × 30 × 30 mm block (3 × 3 × 3 cells) with its centre cell a sealed void, clamped at
    x = 0: (scene, cavity)."""
    cube = box_mesh(hi=(0.045, 0.03, 0.03), divisions=(3, 3, 3))
    centre = cube.vertices[cube.tets].mean(axis=1)
    keep = np.any(np.abs(centre - [0.0225, 0.015, 0.015]) > [0.0075, 0.005, 0.005], axis=1)
    mesh = TetMesh.from_arrays(cube.vertices, cube.tets[keep])
    scene = Scene(SoftBody(mesh, Material(youngs_modulus, 0.45, 1070.0)), tolerance=tolerance)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1), name="clamp"))
    cavity = scene.add(PressureCavity(CavitySurface.from_box(mesh, VOID_LO, VOID_HI, name="void")))
    return scene, cavity


def test_the_docstring_example_runs_as_printed():
    from softsim.backend import ensure_initialized
    import softsim.actuators.pressure as module
    ensure_initialized()
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_pressure_inflates_and_suction_deflates_the_cavity():
    scene, cavity = hollow_block()
    assert cavity.rest_volume == pytest.approx(15e-3 * 10e-3 * 10e-3, rel=1e-12)    # the 15 × 10 × 10 mm void
    assert cavity.volume_growth == 0.0 and cavity.pressure == 0.0
    growth = []
    for p in (-2e3, 2e3, 4e3):
        cavity.set_pressure(p)
        assert scene.solve_static().converged
        growth.append(cavity.volume_growth)
        assert cavity.state() == {"volume": cavity.volume, "volume_growth": cavity.volume_growth, "pressure": p}
    assert growth[0] < 0 < growth[1] < growth[2]
    assert growth[2] == pytest.approx(2 * growth[1], rel=0.05)          # nearly linear at small strain
    assert growth[0] == pytest.approx(-growth[1], rel=0.05)


def test_volume_control_meets_the_volume_and_its_multiplier_is_the_pressure_of_the_same_state():
    """ΔV imposed to 1e-9 relative; the pressure this takes (the multiplier), applied under pressure
    control, gives the same state to solver tolerance."""
    scene, cavity = hollow_block()
    target = 60e-9                                                     # 60 mm³ growth (4 % of 1500 mm³)
    cavity.set_volume_growth(target)
    result = scene.solve_static()
    assert result.converged
    assert abs(cavity.volume_growth - target) <= 1e-9 * target
    held, pressure = scene.body.positions.copy(), cavity.pressure
    assert pressure > 0
    fresh, other = hollow_block()
    other.set_pressure(pressure)
    assert fresh.solve_static().converged
    assert np.abs(fresh.body.positions - held).max() <= 1e-8 * np.abs(scene.displacements).max()
    assert other.volume_growth == pytest.approx(target, rel=1e-8)


def test_switching_modes_continues_from_the_present_pressure():
    scene, cavity = hollow_block()
    cavity.set_pressure(3e3)
    assert scene.solve_static().converged
    cavity.set_volume_growth(cavity.volume_growth)       # hold the volume: the multiplier starts at 3 kPa
    assert cavity._constraint.multiplier == 3e3
    assert scene.solve_static().converged
    assert cavity.pressure == pytest.approx(3e3, rel=1e-8)
    cavity.set_pressure(1e3)                               # back to pressure control: ramps from the held pressure
    assert cavity.control_values("committed") == {"mode": "pressure", "pressure": pytest.approx(3e3, rel=1e-8)}
    assert scene.solve_static().converged


def test_control_and_state_round_trip():
    scene, cavity = hollow_block()
    cavity.set_volume_growth(30e-9)
    assert scene.solve_static().converged
    control, state = scene.control(), scene.state()
    key = "void"
    assert dict(control[key]) == {"mode": "volume", "volume_growth": 30e-9}
    assert state.multipliers[key] == pytest.approx(cavity.pressure) and state.active[key]
    cavity.set_pressure(5e3)
    assert scene.solve_static().converged
    scene.set_control(control)           # the control first (a mode switch starts the multiplier afresh)
    scene.set_state(state)
    assert cavity.mode == "volume" and cavity.pressure == state.multipliers[key]
    assert scene.state() == state


def test_a_load_stepped_pressure_ramps_from_the_committed_one():
    scene, cavity = hollow_block()
    cavity.set_pressure(4e3)
    for s, expected in ((0.0, 0.0), (0.25, 1e3), (1.0, 4e3)):
        cavity.set_load_fraction(s)
        assert cavity.pressure == expected
    assert scene.solve_static().converged
    cavity.set_pressure(6e3)
    cavity.set_load_fraction(0.5)
    assert cavity.pressure == 5e3


# ---------------------------------------------------------------------------- combined actuation
CABLE = np.column_stack([np.linspace(0.043, 0.004, 4), np.full(4, 0.025), np.full(4, 0.005)])


def block_with_cable():
    scene, cavity = hollow_block()
    cable = scene.add(Cable(CABLE, name="cable"))
    return scene, cavity, cable


def test_cables_and_cavities_in_one_scene_volume_displacement_equals_pressure_force():
    """Volume + shortening imposed: the multipliers (pressure, tension), applied as pressure + tension,
    give the same state."""
    scene, cavity, cable = block_with_cable()
    cavity.set_volume_growth(40e-9)
    cable.set_shortening(0.4e-3)
    assert scene.solve_static().converged
    held = scene.body.positions.copy()
    pressure, tension = cavity.pressure, cable.tension
    assert pressure > 0 and tension > 0
    other, other_cavity, other_cable = block_with_cable()
    other_cavity.set_pressure(pressure)
    other_cable.set_tension(tension)
    assert other.solve_static().converged
    assert np.abs(other.body.positions - held).max() <= 1e-7 * np.abs(scene.displacements).max()
    assert other_cavity.volume_growth == pytest.approx(40e-9, rel=1e-7)
    assert other_cable.shortening == pytest.approx(0.4e-3, rel=1e-7)


@pytest.mark.parametrize("dt", [0.02, 0.05])
def test_a_damped_dynamic_inflation_settles_at_the_static_state_whatever_the_time_step(dt):
    """Implicit Euler with a cable and a cavity under pressure + tension (force control) and under
    volume + shortening (exact constraints): heavy mass damping brings both to the static
    equilibrium; the pressure term itself has no time step in it."""
    static, s_cavity, s_cable = block_with_cable()
    s_cavity.set_pressure(3e3)
    s_cable.set_tension(0.3)
    assert static.solve_static().converged
    for mode in ("force", "displacement"):
        scene, cavity, cable = block_with_cable()
        if mode == "force":
            cavity.set_pressure(3e3)
            cable.set_tension(0.3)
        else:
            cavity.set_volume_growth(s_cavity.volume_growth)
            cable.set_shortening(s_cable.shortening)
        integrator = ImplicitEuler(scene, dt, rayleigh_mass=200.0, newton_iterations=10, tolerance=1e-10)
        integrator.run(int(round(1.0 / dt)))
        error = np.abs(scene.body.positions - static.body.positions).max() / np.abs(static.displacements).max()
        assert error < 1e-3, f"{mode}: {error:.2e}"
        if mode == "displacement":
            assert cavity.volume_growth == pytest.approx(s_cavity.volume_growth, rel=1e-8)
            assert cavity.pressure == pytest.approx(3e3, rel=1e-2)


# ---------------------------------------------------------------------------- bad input
def test_bad_settings_are_refused_with_the_reason():
    scene, cavity = hollow_block()
    with pytest.raises(ActuationError, match="pressure must be a finite number"):
        cavity.set_pressure(np.nan)
    with pytest.raises(ActuationError, match="greater than minus the rest volume"):
        cavity.set_volume_growth(-2 * cavity.rest_volume)
    with pytest.raises(ActuationError, match="unknown control mode 'flow'"):
        cavity.set_control_values({"mode": "flow"})
    with pytest.raises(ActuationError, match="surface name or a CavitySurface"):
        PressureCavity(42)


def test_a_surface_of_another_mesh_or_a_missing_name_is_refused():
    scene, cavity = hollow_block()
    with pytest.raises(MeshError, match="no surface named 'cavity_0'"):
        scene.add(PressureCavity())
    small = Scene(SoftBody(box_mesh(hi=(0.01, 0.01, 0.01)), Material(1e5, 0.45)))
    with pytest.raises(MeshError, match="built on a mesh of 64 vertices, the body has 8"):
        small.add(PressureCavity(cavity.surface))


def test_a_surface_that_does_not_point_into_the_cavity_is_refused():
    mesh = box_mesh(hi=(0.01, 0.01, 0.01), divisions=(2, 2, 2))
    outer = CavitySurface.from_faces(mesh, mesh.boundary_faces(), name="outside")   # encloses the solid itself
    scene = Scene(SoftBody(mesh, Material(1e5, 0.45)))
    with pytest.raises(MeshError, match="rest volume is -1000 mm"):
        scene.add(PressureCavity(outer))


def test_a_quadratic_body_is_refused_until_curved_walls_are_supported():
    from softsim.mesh import to_quadratic
    scene, cavity = hollow_block()
    quadratic = to_quadratic(scene.body.mesh)
    body = SoftBody(quadratic, Material(1e5, 0.45), order=2)
    surface = CavitySurface.from_box(quadratic, VOID_LO, VOID_HI)
    with pytest.raises(ActuationError, match="linear .order 1. bodies only"):
        Scene(body).add(PressureCavity(surface))


@pytest.mark.parametrize("hessian", ["projected", "shift"])
def test_every_regularisation_reaches_the_same_inflated_state(hessian):
    """The pressure term's Hessian is indefinite; projected (per-face 9×9 blocks made PSD) or
    shifted, Newton still converges to the state the exact Hessian gives."""
    exact, cavity = hollow_block()
    cavity.set_pressure(8e3)
    assert exact.solve_static().converged
    cube = exact.body.mesh
    scene = Scene(SoftBody(cube, Material(1e5, 0.45, 1070.0)), tolerance=1e-10, hessian=hessian)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    scene.add(PressureCavity(CavitySurface.from_box(cube, VOID_LO, VOID_HI))).set_pressure(8e3)
    assert scene.solve_static().converged
    assert np.abs(scene.body.positions - exact.body.positions).max() <= 1e-7 * np.abs(exact.displacements).max()
