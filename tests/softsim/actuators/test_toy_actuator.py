"""A third actuator, added exactly as ``docs/recipes/actuator.md`` says, works in both modes.

The toy: a piston between two points embedded in the body. Its measure is the distance between
the ends, m(x) = |p_b(x) − p_a(x)| (m), p = Σ w x (barycentric weights); its force f (N) pushes
the ends apart (σ = −1), its stroke is the extension m − m₀ (m), and it is bilateral (a rod pushes
and pulls). Everything but the measure comes from :class:`softsim.actuators.ScalarActuator`.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

from softsim.actuators import ActuatorConstraint, ActuatorForceTerm, ScalarActuator
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.embedding import EmbeddedPoints
from softsim.errors import ActuationError
from softsim.material import Material
from softsim.mesh import beam_mesh
from softsim.scene import Scene
from softsim.terms import BlockPattern

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # tests/softsim: the contract's checks
from test_contract import (  # noqa: E402
    GRADIENT_RTOL, HESSIAN_RTOL, assert_close_matrix, assert_close_vector, fd_gradient, fd_jacobian,
    solver_matrix, solver_objective)


# ---------------------------------------------------------------------------- the recipe's toy
class PistonForce(ActuatorForceTerm):
    """The force mode of a piston: energy −f (m(x) − m₀) (J)."""

    needs_projection = True      # −f ∂²m is negative semi-definite for f > 0


class PistonConstraint(ActuatorConstraint):
    """The stroke mode of a piston: c(x) = m₀ + s − m(x) = 0 (m); its multiplier is the force (N)."""


class Piston(ScalarActuator):
    """A piston between two points embedded in the body (``end_a``, ``end_b``: (3,) m at rest).

    The force (N, ``set_force``) pushes the ends apart (negative: pulls them together); the stroke
    (m, ``set_stroke``) is the extension m − m₀ it holds exactly, its multiplier the force.
    """

    sign = -1.0                  # the force lengthens the piston
    unilateral = False           # a rod pushes and pulls
    stroke_name = "extension"    # the key of the stroke in control_values (the force's: "force")
    force_term, constraint_part = PistonForce, PistonConstraint

    def __init__(self, end_a, end_b, name="piston"):
        self._ends = np.array([end_a, end_b], float)
        super().__init__(name)

    def attach_measure(self, body):
        ends = EmbeddedPoints(body.mesh, self._ends, what="piston end")
        self._vertices, self._dofs = ends.vertices, ends.dofs
        self._w = ends.weights[1] - ends.weights[0]          # p_b − p_a = w @ x[vertices]
        self._rest_length = self.measure(body.mesh.vertices)
        if not self._rest_length > 0:
            raise ActuationError(f"{self.name}: the piston's ends coincide")

    @property
    def rest_measure(self):
        return self._rest_length

    def _axis(self, x):
        d = self._w @ np.asarray(x)[self._vertices]
        return d, np.linalg.norm(d)

    def measure(self, x):
        return float(self._axis(x)[1])

    def measure_gradient(self, x):
        d, length = self._axis(x)
        return self._dofs, np.outer(self._w, d / length).ravel()      # w_j n on vertex j

    def measure_pattern(self):
        return BlockPattern(self._dofs)

    def measure_hessian(self, x, scale, project=False):
        d, length = self._axis(x)
        n = d / length
        if project:                  # w wᵀ ⊗ (I − n nᵀ) is PSD: its scaled copy is PSD iff scale ≥ 0
            scale = max(scale, 0.0)
        return np.kron(np.outer(self._w, self._w), (np.eye(3) - np.outer(n, n)) * (scale / length))


# ---------------------------------------------------------------------------- fixtures
E, NU = 1e5, 0.4


def clamped_bar():
    """A 100 × 20 × 20 mm bar clamped at x = 0 with a piston along its top half, off the axis."""
    scene = Scene(SoftBody(beam_mesh(0.1, 0.02, 0.02, 10, 2), Material(E, NU)))
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    piston = scene.add(Piston([0.02, 0.005, 0.0], [0.09, 0.005, 0.0]))
    return scene, piston


def perturbed(scene, seed=3, amplitude=1e-3):
    rng = np.random.default_rng(seed)
    return scene.body.rest_positions + amplitude * rng.standard_normal(scene.body.rest_positions.shape)


# ---------------------------------------------------------------------------- the measure
def test_the_measure_gradient_and_hessian_match_finite_differences():
    scene, piston = clamped_bar()
    assert piston.rest_measure == pytest.approx(0.07, rel=1e-12)
    x = perturbed(scene)
    dofs, g = piston.measure_gradient(x)
    H = piston.measure_hessian(x, 1.0)

    def gradient(y):                  # ∂m/∂x over every dof
        out = np.zeros(y.size)
        out[dofs] = piston.measure_gradient(y)[1]
        return out
    h = 1e-7
    g_fd = fd_gradient(piston.measure, x, h)
    assert_close_vector(g_fd[dofs], g, GRADIENT_RTOL, "∂m/∂x")
    assert not np.any(np.delete(g_fd, dofs)), "m depends on dofs outside the ones its gradient lists"
    H_fd = fd_jacobian(gradient, x, h)
    assert_close_matrix(H_fd[np.ix_(dofs, dofs)], H, HESSIAN_RTOL, "∂²m/∂x²")
    assert np.allclose(piston.measure_hessian(x, -2.5), -2.5 * H, rtol=1e-14, atol=0)
    assert np.all(np.linalg.eigvalsh(piston.measure_hessian(x, -2.5, project=True)) >= -1e-12)


@pytest.mark.parametrize("mode", ["force", "displacement"])
def test_the_solver_uses_the_exact_derivatives_in_each_mode(mode):
    """Force mode: the solver's gradient is the FD gradient of its energy and its matrix the FD
    Hessian. Displacement mode: the constraint's Jacobian is the FD gradient of c, and the matrix
    gains multiplier × ∂²c."""
    scene, piston = clamped_bar()
    newton = scene.static_solver.newton
    x = perturbed(scene)
    h = 1e-7 * 0.1
    if mode == "force":
        piston.set_force(2.0)
        assert piston.parts() == [piston._force]
        g = solver_objective(newton, x)[1]
        assert_close_vector(fd_gradient(lambda y: solver_objective(newton, y)[0], x, h), g, GRADIENT_RTOL, "gradient")
        K = solver_matrix(newton, x)
        assert_close_matrix(fd_jacobian(lambda y: solver_objective(newton, y)[1], x, h), K, HESSIAN_RTOL, "Hessian")
    else:
        piston.set_stroke(1e-3)
        c = piston.parts()[0]
        assert c is piston._constraint and not c.unilateral
        jac = np.zeros(x.size)
        np.add.at(jac, *c.jacobian(x))
        assert_close_vector(fd_gradient(c.value, x, h), jac, GRADIENT_RTOL, "∂c/∂x")
        d2c = solver_matrix(newton, x, [1.5]) - solver_matrix(newton, x, [0.0])

        def jacobian(y):
            out = np.zeros(y.size)
            np.add.at(out, *c.jacobian(y))
            return out
        assert_close_matrix(d2c, 1.5 * fd_jacobian(jacobian, x, h), HESSIAN_RTOL, "multiplier × ∂²c")


# ---------------------------------------------------------------------------- solves
def test_force_and_stroke_control_reach_the_same_equilibrium():
    scene, piston = clamped_bar()
    piston.set_stroke(2e-4)
    assert scene.solve_static().converged
    force, x_held = piston.force, scene.body.positions
    assert piston.stroke == pytest.approx(2e-4, rel=1e-8)
    assert force > 0, "extending the piston takes a push"
    # Clapeyron: a linear elastic body stores half the work of the load, ½ f s (small strain)
    assert scene.body.elastic_energy() == pytest.approx(0.5 * force * 2e-4, rel=0.01)
    scene.body.positions = scene.body.rest_positions
    piston.set_force(force)
    assert scene.solve_static().converged
    assert piston.force == force and piston.mode == "force"
    assert piston.stroke == pytest.approx(2e-4, rel=1e-6)
    assert np.abs(scene.body.positions - x_held).max() < 1e-9


def test_the_mode_switch_keeps_the_state_continuous():
    """Switching holds the present state: the constraint starts from the force applied so far and
    the force from the multiplier, so the next solve has nothing to do."""
    scene, piston = clamped_bar()
    piston.set_force(1.5)
    assert scene.solve_static().converged
    x_force, stroke = scene.body.positions, piston.stroke
    assert stroke > 0
    piston.set_stroke(stroke)
    assert piston.mode == "displacement" and piston._constraint.multiplier == 1.5
    assert piston.control_values("committed") == {"mode": "displacement", "extension": stroke}
    result = scene.solve_static()
    assert result.converged and result.iterations <= 1
    assert np.abs(scene.body.positions - x_force).max() < 1e-12
    assert piston.force == pytest.approx(1.5, rel=1e-6)
    held = piston.force
    piston.set_force(held)
    assert piston.control_values("committed") == {"mode": "force", "force": held}
    result = scene.solve_static()
    assert result.converged and result.iterations <= 1
    assert np.abs(scene.body.positions - x_force).max() < 1e-12


def test_load_stepping_ramps_the_setting_of_the_mode_in_effect():
    scene, piston = clamped_bar()
    x = perturbed(scene)
    piston.set_force(4.0)                              # a load: from zero
    full = piston.parts()[0].energy(x)
    assert full != 0.0
    piston.set_load_fraction(0.25)
    assert piston.control_values() == {"mode": "force", "force": 1.0}
    assert piston.parts()[0].energy(x) == pytest.approx(0.25 * full, rel=1e-14)
    piston.set_load_fraction(1.0)
    piston.commit()
    piston.set_stroke(1e-3)                            # from the stroke at the switch (0 at rest)
    piston.set_load_fraction(0.5)
    assert piston.target_stroke == pytest.approx(5e-4, rel=1e-14)
    with pytest.raises(ActuationError, match="load stepping cannot switch"):
        piston.set_control_values({"mode": "force", "force": 1.0}, "applied")


def test_bad_settings_are_refused_with_the_actuators_name():
    scene, piston = clamped_bar()
    with pytest.raises(ActuationError, match="piston: force must be a finite number"):
        piston.set_force(float("inf"))
    with pytest.raises(ActuationError, match="piston: extension must be a finite number"):
        piston.set_stroke(float("nan"))
    with pytest.raises(ActuationError, match=r"unknown control mode 'volume' \(force or displacement\)"):
        piston.set_control_values({"mode": "volume", "force": 1.0})
    with pytest.raises(ActuationError, match=r"sign must be \+1.0 or -1.0, got 0.5"):
        type("HalfPiston", (Piston,), {"sign": 0.5})([0.02, 0.0, 0.0], [0.09, 0.0, 0.0])
    with pytest.raises(ActuationError, match="outside the body"):
        Scene(SoftBody(beam_mesh(0.1, 0.02, 0.02, 5, 1), Material(E, NU))).add(Piston([0.05, 0, 0], [0.2, 0, 0]))


def test_the_recipe_shows_this_toy_verbatim():
    """``docs/recipes/actuator.md`` carries the toy's code as it is tested here."""
    source = Path(__file__).read_text(encoding="utf-8")
    toy = source[source.index("class PistonForce("):source.index("# ------------------------------------------------"
                                                                 "---------------------------- fixtures")].rstrip()
    recipe = (Path(__file__).resolve().parents[3] / "docs" / "recipes" / "actuator.md").read_text(encoding="utf-8")
    assert toy in recipe, "docs/recipes/actuator.md and the toy of this test differ: update the recipe"
