"""`SimState` and `Control`: the scene's state and actuation as values that compare exactly, one
save/restore (``scene.state()`` / ``scene.set_state()``), and one load-stepping ramp
(``Control.lerp``)."""
import dataclasses
import io
import pickle

import numpy as np
import pytest

from softsim.actuators import Cable
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.forces import PointLoad
from softsim.material import Material
from softsim.mesh import beam_mesh
from softsim.scene import Scene
from softsim.solver.implicit import ImplicitEuler
from softsim.state import Control, SimState, checkpoint_difference, lerp_values


def _cable_bar(max_iterations=30, gravity=None):
    """A 100 mm bar clamped at x = 0 with a cable along its lower edge."""
    mesh = beam_mesh(0.1, 0.02, 0.02, 10, 2)
    scene = Scene(SoftBody(mesh, Material(1e5, 0.4, 1000.0)), gravity=gravity, max_iterations=max_iterations)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1), name="clamp"))
    pts = np.column_stack([np.linspace(0.095, 0.005, 7), np.full(7, 0.006), np.full(7, -0.006)])
    cable = scene.add(Cable(pts, name="cable"))
    return scene, cable


@pytest.fixture
def solved():
    scene, cable = _cable_bar(gravity=(0.0, 0.0, -9.81))
    load = scene.add(PointLoad([5], (0.0, 0.01, 0.0)))
    cable.set_shortening(0.004)
    scene.solve_static()
    return scene, cable, load


# ------------------------------------------------------------------ SimState
def test_the_values_are_public():
    import softsim
    assert softsim.SimState is SimState and softsim.Control is Control
    assert {"SimState", "Control"} <= set(softsim.__all__)


def test_state_holds_positions_velocities_every_multiplier_and_time(solved):
    scene, cable, _ = solved
    s = scene.state()
    assert np.array_equal(s.positions, scene.positions)
    assert s.velocities is None and s.time == 0.0          # a quasi-static scene has no velocities
    assert dict(s.multipliers) == {"cable": cable._constraint.multiplier} and cable.tension > 0
    assert dict(s.active) == {"cable": True}


def test_save_perturb_restore_gives_an_equal_state(solved):
    scene, cable, _ = solved
    saved = scene.state()
    scene.body.positions = scene.positions + 1e-4
    cable._constraint.multiplier, cable._constraint.active = 123.0, False
    scene.velocities, scene.time = np.ones((scene.body.n_vertices, 3)), 7.0
    assert scene.state() != saved
    scene.set_state(saved)
    assert scene.state() == saved
    assert cable._constraint.multiplier == saved.multipliers["cable"] and cable._constraint.active


def test_state_equality_is_bit_for_bit(solved):
    scene, _, _ = solved
    s = scene.state()
    x = np.array(s.positions)
    x[3, 1] = np.nextafter(x[3, 1], np.inf)                  # one ulp
    t = s.replace(positions=x)
    assert t != s and "positions differ by up to" in s.difference(t)
    assert s.replace(time=1e-300) != s
    assert s.replace(multipliers={"cable": np.nextafter(s.multipliers["cable"], 0)}) != s
    assert s.replace(velocities=np.zeros_like(x)) != s
    assert SimState(np.array(s.positions), None, dict(s.multipliers), dict(s.active), 0.0, s.displacements) == s
    if s.displacements is not None:      # a solved state: its displacements are part of it
        assert "displacements" in s.difference(s.replace(displacements=None))
        u = np.array(s.displacements)
        u[3, 1] = np.nextafter(u[3, 1], np.inf)
        assert s.replace(displacements=u) != s


def test_a_solved_state_restores_the_displacements_bit_for_bit(solved):
    """A solve sets the body's displacements u; its positions are X + u, from which X + u − X
    does not give u back to the last bit. The state records u, and a restored body holds both
    arrays exactly as saved, so a solve that starts from it starts from the same bits."""
    scene, cable, _ = solved
    body = scene.body
    s = scene.state()
    assert s.displacements is not None
    assert not np.array_equal(s.positions - body.rest_positions, s.displacements)   # the bits positions lose
    assert np.array_equal(s.displacements, body.displacements)
    body.positions = s.positions                           # restored from the positions alone
    assert not np.array_equal(body.displacements, s.displacements)
    scene.set_state(s)
    assert np.array_equal(body.displacements, s.displacements) and np.array_equal(body.positions, s.positions)
    assert scene.state() == s
    control = scene.control()
    cable.set_shortening(0.005)                             # the next solve, continued ...
    scene.solve_static()
    continued = scene.state()
    scene.set_control(control)
    scene.commit()
    body.positions = s.positions + 1e-4
    scene.set_state(s)                                     # ... and from the restored state
    cable.set_shortening(0.005)
    scene.solve_static()
    assert scene.state() == continued


def test_a_state_whose_displacements_are_its_positions_minus_the_rest_records_none(solved):
    scene, _, _ = solved
    scene.body.positions = scene.positions                  # u = x − X exactly
    s = scene.state()
    assert s.displacements is None and "state__displacements" not in s.to_arrays()


def test_a_state_written_without_displacements_restores_its_positions_as_before(solved):
    """Checkpoints written before states recorded the displacements hold positions only: they
    load, and restore the positions (the displacements x − X), as they did."""
    scene, _, _ = solved
    s = scene.state()
    old = {k: v for k, v in s.to_arrays().items() if k != "state__displacements"}
    assert "state__displacements" in s.to_arrays()
    loaded = SimState.from_arrays(old)
    assert loaded.displacements is None and loaded != s
    scene.set_state(loaded)
    assert np.array_equal(scene.positions, s.positions)
    assert np.array_equal(scene.body.displacements, s.positions - scene.body.rest_positions)
    assert scene.state() == loaded                         # and reads back as it was written


def test_new_positions_drop_the_displacements_and_a_mismatched_pair_is_refused(solved):
    scene, _, _ = solved
    s = scene.state()
    moved = s.replace(positions=s.positions + 1e-3)
    assert moved.displacements is None                     # they belonged to the old positions
    scene.set_state(moved)
    assert np.array_equal(scene.positions, moved.positions)
    with pytest.raises(ValueError, match="displacements are not the positions minus the rest positions"):
        scene.set_state(s.replace(displacements=s.displacements + 1e-6))
    with pytest.raises(ValueError, match="displacements must have the positions' shape"):
        s.replace(displacements=np.zeros((2, 3)))


def test_a_state_is_a_frozen_value(solved):
    scene, _, _ = solved
    s = scene.state()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.time = 1.0
    with pytest.raises(ValueError):
        s.positions[0, 0] = 1.0                             # read-only
    with pytest.raises(TypeError):
        s.multipliers["cable"] = 0.0
    scene.body.positions = scene.positions + 1e-3            # the scene moves on, the value does not
    assert not np.array_equal(s.positions, scene.positions)
    with pytest.raises(TypeError):
        hash(s)


def test_state_and_control_survive_npz_without_pickle_and_pickle(solved):
    scene, _, _ = solved
    scene.velocities, scene.time = np.full((scene.body.n_vertices, 3), 0.25), 0.125
    s, c = scene.state(), scene.control()
    buf = io.BytesIO()
    np.savez(buf, **s.to_arrays(), **c.to_arrays())
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    assert SimState.from_arrays(arrays) == s and Control.from_arrays(arrays) == c
    assert checkpoint_difference({**s.to_arrays(), **c.to_arrays()}, arrays) is None
    assert pickle.loads(pickle.dumps(s)) == s and pickle.loads(pickle.dumps(c)) == c


def test_set_state_refuses_a_state_of_another_scene(solved):
    scene, _, _ = solved
    s = scene.state()
    with pytest.raises(ValueError, match="the state has 3 vertices"):
        scene.set_state(SimState(np.zeros((3, 3))))
    with pytest.raises(ValueError, match=r"constraints \[\] do not match the scene's \['cable'\]"):
        scene.set_state(s.replace(multipliers={}, active={}))
    with pytest.raises(ValueError, match="velocities must have the positions' shape"):
        s.replace(velocities=np.zeros((2, 3)))
    with pytest.raises(TypeError, match="expected a SimState"):
        scene.set_state(s.positions)


def _two_cables():
    scene, first = _cable_bar()
    pts = np.column_stack([np.linspace(0.095, 0.005, 7), np.full(7, -0.006), np.full(7, -0.006)])
    second = scene.add(Cable(pts))                               # a cable's default name, given already
    third = scene.add(Cable(pts * [1, -1, -1]))                  # and again
    for c in (first, second, third):
        c.set_shortening(0.002)
    scene.solve_static()
    return scene, first, second, third


def test_components_are_keyed_by_a_stable_name_and_a_removal_renames_no_other():
    scene, first, second, third = _two_cables()
    saved = scene.state()
    assert list(saved.multipliers) == ["cable", "cable-2", "cable-3"]
    assert list(scene.control()) == ["clamp", "cable", "cable-2", "cable-3"]
    scene.remove(second)
    assert scene.key_of(third) == "cable-3"                     # not renumbered
    remaining = {k: v for k, v in saved.multipliers.items() if k != "cable-2"}
    old = saved.replace(multipliers=remaining, active={k: saved.active[k] for k in remaining})
    third._constraint.multiplier = 0.0
    scene.set_state(old)                                        # an old state of the remaining ones
    assert third._constraint.multiplier == saved.multipliers["cable-3"] and scene.state() == old
    scene.add(second)
    assert scene.key_of(second) == "cable-4"                    # a key once given is never given again
    with pytest.raises(ValueError, match="is not a component of this scene"):
        scene.key_of(Cable(np.zeros((2, 3))))


def test_states_and_controls_keyed_by_position_still_load():
    scene, first, second, third = _two_cables()
    saved, control = scene.state(), scene.control()
    positional = {"cable": "1-cable", "cable-2": "2-cable", "cable-3": "3-cable"}
    old = saved.replace(multipliers={positional[k]: m for k, m in saved.multipliers.items()},
                        active={positional[k]: a for k, a in saved.active.items()})
    old_control = Control({{"clamp": "0-clamp"}.get(k, positional.get(k)): v for k, v in control.values.items()})
    for c in (first, second, third):
        c._constraint.multiplier = 0.0
    scene.set_state(old)
    scene.set_control(old_control)
    assert scene.state() == saved and scene.control("requested") == control


# ------------------------------------------------------------------ Control
def test_control_holds_every_actuation(solved):
    scene, cable, load = solved
    c = scene.control()
    assert list(c) == ["Gravity", "clamp", "cable", "PointLoad"]
    assert np.array_equal(c["Gravity"]["acceleration"], [0.0, 0.0, -9.81])
    assert c["clamp"]["enabled"] is True and c["clamp"]["targets"].shape == (len(scene.components[1].vertices), 3)
    assert dict(c["cable"]) == {"mode": "displacement", "shortening": 0.004}
    assert np.array_equal(c["PointLoad"]["force"], [[0.0, 0.01, 0.0]])
    cable.set_tension(0.5)
    assert dict(scene.control()["cable"]) == {"mode": "force", "tension": 0.5}


def test_set_control_requests_the_saved_actuation(solved):
    scene, cable, load = solved
    saved = scene.control()
    cable.set_tension(0.3)
    scene.gravity.set((0.0, -1.0, 0.0))
    load.set((1.0, 0.0, 0.0))
    scene.components[1].disable()
    assert scene.control() != saved and "Gravity acceleration" in saved.difference(scene.control())
    scene.set_control(saved)
    assert scene.control() == saved == scene.control("requested")
    scene.solve_static()
    assert scene.control() == saved == scene.control("committed")


def test_lerp_is_exact_at_zero_and_one_and_ramps_numbers_only():
    committed = Control({"a": {"x": 1.0, "v": np.array([1.0, -3.0]), "mode": "force", "on": False}})
    requested = Control({"a": {"x": 1e-20, "v": np.array([1e-20, 2.0]), "mode": "displacement", "on": True}})
    assert 1.0 + 1.0 * (1e-20 - 1.0) != 1e-20                 # c + s(r - c) at s = 1 is not r
    assert Control.lerp(committed, requested, 1.0) == requested
    at0 = Control.lerp(committed, requested, 0.0)
    assert np.array_equal(at0["a"]["v"], committed["a"]["v"]) and at0["a"]["x"] == 1.0
    assert at0["a"]["mode"] == "displacement" and at0["a"]["on"] is True   # switches do not ramp
    half = Control.lerp(committed, requested, 0.5)
    assert half["a"]["x"] == 1.0 + 0.5 * (1e-20 - 1.0)
    assert np.array_equal(half["a"]["v"], [1.0 + 0.5 * (1e-20 - 1.0), -0.5])
    with pytest.raises(ValueError, match=r"load fraction must be in \[0, 1\]"):
        lerp_values({"x": 0.0}, {"x": 1.0}, 1.5)
    with pytest.raises(ValueError, match="different components"):
        Control.lerp(committed, Control({}), 0.5)


def test_load_stepping_ramps_with_control_lerp_and_reaches_the_direct_answer(monkeypatch):
    """5 Newton iterations cannot pull the cable 20 mm at once: the solve is retried in
    increments, each a ``Control.lerp`` of the committed and requested controls; it ends exactly
    at the requested control, at the equilibrium a solve with 100 iterations finds."""
    direct, cable = _cable_bar(max_iterations=100)
    cable.set_shortening(0.02)
    assert direct.solve_static().converged
    scene, cable = _cable_bar(max_iterations=5)
    cable.set_shortening(0.02)
    requested = scene.control()
    fractions = []
    real = Control.lerp

    def recording(committed, requested_, fraction):
        fractions.append(fraction)
        return real(committed, requested_, fraction)

    monkeypatch.setattr(Control, "lerp", staticmethod(recording))
    result = scene.solve_static()
    assert result.converged and result.load_steps > 1
    assert fractions[-1] == 1.0 and len(fractions) >= result.load_steps and 0 < fractions[0] < 1
    assert scene.control() == requested == scene.control("committed")
    scale = np.abs(direct.displacements).max()
    assert np.abs(scene.positions - direct.positions).max() < 1e-7 * scale
    assert cable.tension == pytest.approx(direct.components[1].tension, rel=1e-6)


def test_a_component_ramps_with_the_same_lerp(solved):
    scene, cable, load = solved
    load.set((0.0, 0.03, 0.0))
    load.set_load_fraction(0.5)
    assert np.array_equal(load.force, lerp_values({"force": np.array([[0.0, 0.01, 0.0]])},
                                                  {"force": np.array([[0.0, 0.03, 0.0]])}, 0.5)["force"])
    load.set_load_fraction(1.0)
    assert np.array_equal(load.force, [[0.0, 0.03, 0.0]])


# ------------------------------------------------------------------ integrator
def test_the_integrators_velocities_and_time_are_in_the_state():
    scene, cable = _cable_bar(gravity=(0.0, 0.0, -9.81))
    dyn = ImplicitEuler(scene, dt=1e-3, rayleigh_mass=1.0, rayleigh_stiffness=1e-3, newton_iterations=3)
    dyn.run(3)
    s = scene.state()
    assert s.time == dyn.time == pytest.approx(3e-3) and np.any(s.velocities)
    assert np.array_equal(s.velocities, dyn.velocities)
    dyn.run(2)
    after = scene.state()
    scene.set_state(s)
    assert dyn.time == s.time and np.array_equal(dyn.velocities, s.velocities)
    dyn.run(2)
    assert scene.state() == after                         # the same two steps, bit for bit


def _driven_beam(linear_solver="auto"):
    """A damped beam, clamped at x = 0, its tip loaded by a force that turns with time."""
    body = SoftBody(beam_mesh(0.1, 0.01, 0.01, 10, 2), Material(1e6, 0.3, 1000.0))
    scene = Scene(body, gravity=(0.0, 0.0, -9.81))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    tip = np.flatnonzero(np.isclose(body.rest_positions[:, 0], 0.1))
    load = scene.add(PointLoad(tip, np.zeros((len(tip), 3))))
    dyn = ImplicitEuler(scene, dt=0.01, rayleigh_mass=0.1, rayleigh_stiffness=0.01, newton_iterations=1,
                        tolerance=0.0, linear_solver=linear_solver)

    def run(n):
        for _ in range(n):
            load.force[:, 2] = 0.5 / len(tip) * np.sin(2 * np.pi * 2.0 * dyn.time)
            dyn.step()
    return scene, dyn, run


def test_the_fast_steps_memory_is_in_the_integrators_checkpoint_and_a_restored_run_repeats_it_bit_for_bit():
    from softsim.solver.checkpoint import IntegratorCheckpoint
    scene, dyn, run = _driven_beam()
    assert dyn.step_strategy().name == "warp_pcg_fast"             # the default one-iteration step
    run(8)
    saved = dyn.checkpoint()
    assert saved.state == scene.state() and saved.steps == 8
    memory = saved.memory
    assert {"matrix_data", "reference_rotations", "history0"} <= set(memory)   # preconditioner, warm start
    assert memory["history0"].shape[0] == 4                     # the last four solutions (cubic start)
    assert not any("solver" in k for k in scene.state().to_arrays())   # the physical state holds no cache
    arrays = io.BytesIO()
    np.savez(arrays, **saved.to_arrays())
    arrays.seek(0)
    loaded = IntegratorCheckpoint.from_arrays(dict(np.load(arrays, allow_pickle=False)))
    assert loaded == saved
    run(12)
    original = dyn.checkpoint()
    # a new scene and integrator, as a resumed run builds them, continued from the checkpoint
    other, other_dyn, run_other = _driven_beam()
    other_dyn.restore(loaded)
    assert other_dyn.checkpoint() == saved
    run_other(12)
    assert other_dyn.checkpoint() == original
    # without the memory the steps start CG elsewhere: the same to the CG tolerance, not the same bits
    bare, bare_dyn, run_bare = _driven_beam()
    bare_dyn.restore(loaded.replace(memory={}))
    run_bare(12)
    difference = bare.state().difference(original.state)
    assert difference is not None and difference.startswith("positions")
    assert np.abs(bare.state().positions - original.state.positions).max() < 1e-6


def test_a_checkpoint_written_with_the_memory_inside_the_state_still_loads():
    from softsim.solver.checkpoint import IntegratorCheckpoint
    scene, dyn, run = _driven_beam()
    run(3)
    saved = dyn.checkpoint()
    old_form = saved.to_arrays(steps=False)                     # the keys of a state with its memory inside
    assert any(k.startswith("state__solver__") for k in old_form)
    assert IntegratorCheckpoint.from_arrays(old_form) == saved.replace(steps=0)
    assert SimState.from_arrays(old_form) == saved.state


def test_a_solver_memory_is_compared_bit_for_bit_and_read_only(solved):
    from softsim.solver.checkpoint import IntegratorCheckpoint
    s = IntegratorCheckpoint(solved[0].state())
    a = s.replace(memory={"solver": np.array("warp_pcg_fast"), "history0": np.ones((2, 3))})
    assert a == s.replace(memory={"solver": np.array("warp_pcg_fast"), "history0": np.ones((2, 3))})
    assert a != s and "solver memories differ" in a.difference(s)
    b = a.replace(memory={"solver": np.array("warp_pcg_fast"), "history0": np.ones((2, 3)) + 1e-16 * 4})
    assert "solver memory history0" in b.difference(a)
    with pytest.raises(ValueError):
        a.memory["history0"][0, 0] = 2.0
    with pytest.raises(TypeError, match="solver memory 'x'"):
        s.replace(memory={"x": np.array([object()])})
    assert pickle.loads(pickle.dumps(a)) == a
