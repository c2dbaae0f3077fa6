"""Bodies that do not touch evolve in a body set as each does alone: the set's state, its stacked
elasticity and damping, its adapters change nothing but the numbering."""
import numpy as np

from softsim import Material, Scene, SoftBody, box_mesh
from softsim.actuators import Cable
from softsim.constraints import FixedBox
from softsim.mesh import to_quadratic
from softsim.multibody import BodySet
from softsim.solver import ImplicitEuler


def _bar(y, quadratic=False):
    mesh = box_mesh((0, y, 0), (0.1, y + 0.01, 0.01), (8, 1, 1))
    return SoftBody(to_quadratic(mesh) if quadratic else mesh, Material(1e5, 0.45, 1000.0))


def _dress(scene, y, **where):
    scene.add(FixedBox((-1, -1, -1), (1e-9, 1, 1)), **where)
    points = np.column_stack([np.linspace(0.09, 0.01, 4), np.full(4, y + 0.008), np.full(4, 0.005)])
    scene.add(Cable(points, name=f"cable{y}"), **where).set_shortening(0.002)


def test_two_separate_bars_in_a_set_move_as_each_alone():
    alone = [Scene(_bar(0.0), gravity=(0, 0, -9.81)), Scene(_bar(0.05, quadratic=True), gravity=(0, 0, -9.81))]
    for s, y in zip(alone, (0.0, 0.05)):
        _dress(s, y)
    a, b = _bar(0.0), _bar(0.05, quadratic=True)
    together = Scene(BodySet([a, b]), gravity=(0, 0, -9.81))
    _dress(together, 0.0, body=a)
    _dress(together, 0.05, body=b)
    options = dict(rayleigh_mass=1.0, rayleigh_stiffness=0.01, newton_iterations=20, tolerance=1e-11,
                   linear_solver="pardiso")
    integrators = [ImplicitEuler(s, 2e-3, **options) for s in alone]
    joint = ImplicitEuler(together, 2e-3, **options)
    for _ in range(3):
        for i in integrators:
            assert i.step().converged
        assert joint.step().converged
    for body, s in zip((a, b), alone):
        scale = np.abs(s.body.displacements).max()
        assert scale > 1e-4                                        # they moved (a sag and a pull)
        np.testing.assert_allclose(body.positions, s.body.positions, rtol=0, atol=1e-8 * scale)
    tensions = [c.tension for c in together.components if isinstance(c, Cable)]
    expected = [c.tension for s in alone for c in s.components if isinstance(c, Cable)]
    np.testing.assert_allclose(tensions, expected, rtol=1e-7)
    kinetic = sum(i.kinetic_energy() for i in integrators)
    assert kinetic > 0 and abs(joint.kinetic_energy() - kinetic) <= 1e-6 * kinetic
