"""The line search's second-order correction (Maratos effect): a Newton step meets the
constraints only to first order, so along a curved constraint the l1 merit E + ν|c| can reject
the very step that converges quadratically. The correction moves the trial point back onto the
constraints (to second order) with the step's own factorisation (d = −Y (J Y)⁻¹ c(x + dx),
Y = K⁻¹Jᵀ) before the merit test.

Specification: Powell's example (Nocedal & Wright, *Numerical Optimization*, Example 15.4:
min 2(x₁² + x₂² − 1) − x₁ on the unit circle, solution (1, 0), multiplier −3/2): from a point on
the circle the full step raises the merit and is cut without the correction, and is taken with
it, landing quadratically close to the solution; and on a body pulled by a cable the correction
solves J d = −c at the trial point and leaves the equilibrium unchanged."""
import numpy as np
import pytest

from softsim.actuators import Cable
from softsim.body import SoftBody
from softsim.constraints import FixedBox
from softsim.material import Material
from softsim.mesh import beam_mesh
from softsim.scene import Scene
from softsim.solver.line_search import BacktrackingLineSearch


class PowellProblem:
    """Powell's problem in the interface the line search calls (one vertex; z is a decoupled
    quadratic z², so the example lives in the xy plane), with its exact Lagrangian Hessian."""
    terms = ()

    def trial(self, u, alpha, dx):
        return u + alpha * dx

    def evaluate(self, u):
        x1, x2, x3 = u[0]
        g = np.array([4 * x1 - 1, 4 * x2, 2 * x3])
        return 2 * (x1 ** 2 + x2 ** 2 - 1) - x1 + x3 ** 2, g, float(np.linalg.norm(g)), 0.0, u

    def constraint_state(self, x):
        x1, x2, _ = x[0]
        return np.array([x1 ** 2 + x2 ** 2 - 1]), [(np.arange(3), np.array([2 * x1, 2 * x2, 0.0]))]

    def residual(self, g, vals, jacs, T, active, f_int, f_ext):
        r = g + T[0] * jacs[0][1]
        return r, float(np.linalg.norm(r)), float(abs(vals[0]))

    def max_step(self, x, dx):
        return 1.0

    def is_valid(self, x):
        return True

    def restore(self, u):
        return u

    def kkt_step(self, x, T):
        """The Newton step and new multiplier at x with multiplier T; stores J, Y = K⁻¹Jᵀ."""
        _, g, *_ = self.evaluate(x)
        vals, jacs = self.constraint_state(x)
        K = np.diag([4 + 2 * T, 4 + 2 * T, 2.0])
        J = jacs[0][1][None, :]
        A = np.block([[K, J.T], [J, np.zeros((1, 1))]])
        sol = np.linalg.solve(A, -np.concatenate([g, vals]))
        self.J, self.Y = J, np.linalg.solve(K, J.T)
        return sol[:3], sol[3:]

    def second_order_correction(self, vals, active):
        return -(self.Y @ np.linalg.solve(self.J @ self.Y, vals))


def _search(second_order_correction, theta=0.3):
    """The accepted point of the line search from (cos θ, sin θ) with the exact multiplier."""
    p = PowellProblem()
    u = np.array([[np.cos(theta), np.sin(theta), 0.0]])
    T = np.array([-1.5])
    dx, T_new = p.kkt_step(u, T[0])
    energy, g, f_int, f_ext, x = p.evaluate(u)
    vals, jacs = p.constraint_state(x)
    _, rel, cviol = p.residual(g, vals, jacs, T, None, f_int, f_ext)
    search = BacktrackingLineSearch(second_order_correction=second_order_correction)
    s = search.search(p, u, x, T, T_new - T, dx, T_new, energy, g, vals, np.array([True]), rel, cviol, 0, "", [])
    return u, dx, s


def test_powell_full_step_is_cut_without_the_correction():
    u, dx, s = _search(False)
    assert np.linalg.norm(s.u - u) < 0.6 * np.linalg.norm(dx)      # backtracked


def test_powell_full_step_is_taken_with_the_correction_and_lands_quadratically_close():
    theta = 0.3
    u, dx, s = _search(True, theta)
    solution = np.array([1.0, 0.0, 0.0])
    error = np.linalg.norm(s.u[0] - solution)
    assert error < theta ** 2 / 4                          # measured 1.0e-3 (0.26 without: cut to 1/8)
    assert abs(s.vals[0]) < 0.1 * abs(PowellProblem().constraint_state(u + dx)[0][0])
    assert error < 0.5 * np.linalg.norm(_search(False, theta)[2].u[0] - solution)


def _cable_bar(shortening, second_order_correction):
    mesh = beam_mesh(0.1, 0.02, 0.02, 10, 2)
    scene = Scene(SoftBody(mesh, Material(1e5, 0.4)), max_iterations=60)
    scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    pts = np.column_stack([np.linspace(0.095, 0.005, 7), np.full(7, 0.006), np.full(7, -0.006)])
    cable = scene.add(Cable(pts, name="c"))
    scene.static_solver.newton.line_search.second_order_correction = second_order_correction
    cable.set_shortening(shortening)
    return scene, cable


def test_the_correction_meets_the_cable_at_the_trial_point_to_second_order():
    """J d = −c(x + dx) with the step's J, and the cable's violation at x + dx + d is a small
    fraction of that at x + dx (the first Newton step of a pull from 20 to 22 mm)."""
    scene, cable = _cable_bar(0.02, True)
    scene.solve_static()
    cable.set_shortening(0.022)
    p = scene.static_solver.newton.problem
    u, T, active = p.begin()
    try:
        energy, g, f_int, f_ext, x = p.evaluate(u)
        vals, jacs = p.constraint_state(x)
        p.activate_violated(vals, active)
        K = p.matrix(p.assemble(x, T, active))
        linear = scene.static_solver.newton.strategy.linear
        dx, T_new, active = p.kkt_step(linear.factorize(K, p.pattern.id), g, vals, jacs, active)
        dx3 = dx.reshape(-1, 3)
        xt = p.evaluate(p.trial(u, 1.0, dx3))[4]
        ct = p.constraint_state(xt)[0]
        d = p.second_order_correction(ct, active)
        d_, J = jacs[0]
        assert float(J @ d[d_]) == pytest.approx(-ct[0], rel=1e-9)
        xc = p.evaluate(p.trial(u, 1.0, dx3 + d.reshape(-1, 3)))[4]
        assert abs(p.constraint_state(xc)[0][0]) < 0.2 * abs(ct[0])
    finally:
        p.end(u, T, active)
        p.end_solve()


@pytest.mark.parametrize("shortening", [0.02, 0.04])
def test_the_correction_leaves_the_cable_bar_equilibrium_unchanged(shortening):
    on, cable_on = _cable_bar(shortening, True)
    off, cable_off = _cable_bar(shortening, False)
    r_on, r_off = on.solve_static(), off.solve_static()
    assert r_on.iterations <= r_off.iterations
    assert np.abs(on.body.positions - off.body.positions).max() < 1e-7
    assert cable_on.tension == pytest.approx(cable_off.tension, rel=1e-6)
