"""Load stepping of the static solver: when the full load does not converge, every component's
change is applied in increments (gravity and point loads included), and a failed increment is
undone completely — positions *and* the cables' multipliers and active sets."""
import numpy as np
import pytest

from softsim.actuators import Cable
from softsim.assets import softrobots_asset
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.errors import SolverDivergedError
from softsim.material import Material
from softsim.mesh import beam_mesh, load_mesh
from softsim.scene import Scene


def test_the_trunk_sagging_under_its_own_weight_converges_by_load_stepping():
    """SoftRobots' trunk (195 mm, E = 450 kPa, ν = 0.45), clamped at its base and held
    horizontally: at full gravity Newton does not converge from the rest shape (30 iterations),
    in increments it does. With gravity ignoring the load fraction every increment was the full
    load and the solve failed with 'reached 0.0% of the load'."""
    mesh = load_mesh(softrobots_asset("trunk.stl"), target_tets=2000)
    lo, hi = mesh.bounding_box()
    scene = Scene(SoftBody(mesh, Material(450e3, 0.45, 1070.0)), gravity=(0.0, -9.81, 0.0))
    scene.add(FixedBox(lo - 1.0, [hi[0] + 1.0, hi[1] + 1.0, lo[2] + 0.004]))
    result = scene.solve_static()
    assert result.converged and result.load_steps > 1
    assert scene.gravity.acceleration == pytest.approx([0.0, -9.81, 0.0])   # the full load at the end
    tip = mesh.vertices[:, 2] > hi[2] - 1e-3
    sag = -scene.displacements[tip, 1].mean()
    assert 0.05 < sag < 0.195              # a large deflection, well below the length


@pytest.fixture
def cable_bar():
    mesh = beam_mesh(0.1, 0.02, 0.02, 10, 2)
    scene = Scene(SoftBody(mesh, Material(1e5, 0.4)), max_iterations=3)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    pts = np.column_stack([np.linspace(0.095, 0.005, 7), np.full(7, 0.006), np.full(7, -0.006)])
    cable = scene.add(Cable(pts, name="c"))
    return scene, cable


def test_a_failed_attempt_is_undone_including_the_cable_multipliers(cable_bar):
    """Every retry starts from the multipliers and active set of the last converged state, not
    from those the failed attempt left behind."""
    scene, cable = cable_bar
    newton = scene.static_solver.newton
    real_minimize = newton.minimize
    starts = []          # (fraction of the shortening, multiplier, active) at the start of each attempt

    def recording_minimize(where=""):
        c = cable._constraint
        starts.append((cable.target_shortening, c.multiplier, c.active))
        return real_minimize(where)

    newton.minimize = recording_minimize
    cable.set_shortening(0.03)       # 3 Newton iterations cannot reach 30 mm at once
    try:
        scene.solve_static()
    except SolverDivergedError:
        pass
    assert len(starts) > 2
    assert starts[0][1:] == (0.0, True)
    assert starts[1][1:] == starts[0][1:], "the retry inherited the failed attempt's multiplier"
    # a halved increment restarts from the same converged state as the failed one
    for (s_prev, *state_prev), (s_next, *state_next) in zip(starts[1:], starts[2:]):
        if s_next < s_prev:
            assert state_next == state_prev


def test_scene_snapshot_restores_positions_and_every_solver_state(cable_bar):
    scene, cable = cable_bar
    scene.static_solver.newton.max_iterations = 30
    cable.set_shortening(0.005)
    scene.solve_static()
    saved = scene.snapshot()
    tension, x = cable.tension, scene.positions
    cable._constraint.multiplier, cable._constraint.active = 123.0, False
    scene.body.positions = x + 1e-3
    scene.restore(saved)
    assert np.array_equal(scene.positions, x)
    assert cable.tension == tension and cable._constraint.active
