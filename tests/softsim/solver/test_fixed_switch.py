"""Fixed regions switched at run time fix their vertices where they are at the switch (the
inchworm's legs): the body does not jump, and the newly fixed vertices stay put afterwards."""
import numpy as np

from _solver_helpers import L, cantilever
from softsim.constraints import FixedBox
from softsim.solver import ImplicitEuler


def tip_box():
    return FixedBox((L - 1e-9, -1, -1), (1, 1, 1), enabled=False, name="tip")


def test_static_switch_keeps_the_body_where_it_was():
    scene = cantilever((20, 2, 2), youngs_modulus=1e6, poisson_ratio=0.3)
    tip = scene.add(tip_box())
    scene.solve_static()
    bent = scene.body.positions
    assert np.abs(bent - scene.body.rest_positions).max() > 1e-3   # it really sagged
    tip.enable()                       # fix the tip where it hangs now: still an equilibrium
    scene.solve_static()
    assert np.abs(scene.body.positions - bent).max() < 1e-9
    scene.clamp.disable()              # release the root: the beam now hangs from its tip
    scene.solve_static()
    x = scene.body.positions
    assert np.array_equal(x[tip.vertices], bent[tip.vertices])
    root = scene.clamp.vertices
    assert np.abs(x[root] - bent[root]).max() > 1e-3               # the released end moved


def test_switch_during_dynamics():
    scene = cantilever((20, 2, 2), youngs_modulus=1e6, poisson_ratio=0.3)
    tip = scene.add(tip_box())
    integrator = ImplicitEuler(scene, 0.005, rayleigh_mass=2.0, newton_iterations=3)
    integrator.run(10)
    moving = np.abs(integrator.velocities[tip.vertices]).max()
    assert moving > 1e-3                                          # the tip is falling at the switch
    at_switch = scene.body.positions
    tip.enable()
    integrator.run(5)
    x = scene.body.positions
    assert np.array_equal(x[tip.vertices], at_switch[tip.vertices])
    assert np.abs(integrator.velocities[tip.vertices]).max() == 0.0
    free = np.setdiff1d(np.arange(scene.body.n_vertices), np.concatenate([tip.vertices, scene.clamp.vertices]))
    assert np.abs(x[free] - at_switch[free]).max() > 1e-5        # the rest still moves
