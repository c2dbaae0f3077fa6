"""A new term, added exactly as the README's "How to add a new term" says, passes the contract
and gives the analytic static answer.

The toy: springs tying vertices v to points p_v, E = ½ Σ_v k_v |x_v − p_v|² (J), gradient
k_v (x_v − p_v) (N), Hessian k_v I₃ on each tied vertex (a diagonal pattern, N/m).
"""
import sys
from pathlib import Path

import numpy as np
import pytest

from softsim.body import SoftBody
from softsim.constraints import PotentialForce
from softsim.material import Material
from softsim.mesh import beam_mesh
from softsim.scene import Scene
from softsim.terms import DiagonalPattern, Operator

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # tests/softsim: the contract's checks
from test_contract import (  # noqa: E402
    GRADIENT_RTOL, HESSIAN_RTOL, LENGTH, SUM_RTOL, _pattern_mask, assert_close_matrix, assert_close_vector,
    dense_gradient, fd_gradient, fd_jacobian, solver_matrix, solver_objective, solver_terms)


# ---------------------------------------------------------------------------- the README's recipe
class Tether(PotentialForce):
    """Springs tying ``vertices`` to ``points`` ((k, 3) m) with stiffnesses ``k`` (N/m, one or one
    per vertex): E = ½ Σ k_v |x_v − p_v|²."""

    def __init__(self, vertices, points, k):
        self.vertices = np.atleast_1d(np.asarray(vertices, dtype=np.int64))
        self.points = np.asarray(points, float).reshape(len(self.vertices), 3)
        self.k = np.broadcast_to(np.asarray(k, float), (len(self.vertices),)).copy()
        if not np.all(self.k > 0):
            raise ValueError("tether: stiffness k must be > 0 N/m")

    def attach(self, body):
        super().attach(body)
        self._dofs = (3 * self.vertices[:, None] + np.arange(3)).ravel()
        self._pattern = DiagonalPattern(self._dofs)

    def energy(self, x):
        d = x[self.vertices] - self.points
        return 0.5 * float(np.sum(self.k[:, None] * d * d))

    def gradient(self, x):
        return self._dofs, (self.k[:, None] * (x[self.vertices] - self.points)).ravel()

    def pattern(self):
        return self._pattern

    def hessian(self, x, project=False):
        return np.repeat(self.k, 3)


# ---------------------------------------------------------------------------- the checks
def _bar(gravity=None):
    return Scene(SoftBody(beam_mesh(LENGTH, 0.02, 0.02, 4, 1), Material(1e5, 0.4, 1070.0)), gravity=gravity)


def test_the_toy_term_passes_the_contract_checks():
    scene = _bar(gravity=(0.0, 0.0, -9.81))
    body = scene.body
    tether = scene.add(Tether([3, 11], body.rest_positions[[3, 11]] + [0.0, 0.001, 0.0], [40.0, 70.0]))
    newton = scene.static_solver.newton
    rng = np.random.default_rng(0)
    x = body.rest_positions + 1e-3 * rng.standard_normal(body.rest_positions.shape)
    h = 1e-7 * LENGTH
    terms, _ = solver_terms(newton)
    assert tether in terms
    # gradient: FD of the energy
    assert_close_vector(fd_gradient(tether.energy, x, h), dense_gradient(tether, x), GRADIENT_RTOL, "gradient")
    # Hessian: FD of the gradient, inside the pattern, as assembled
    H_fd = fd_jacobian(lambda y: dense_gradient(tether, y), x, h)
    assert not np.any(H_fd[~_pattern_mask(tether.pattern(), x.size)])
    assert_close_matrix(H_fd, solver_matrix(newton, x, terms=[tether]), HESSIAN_RTOL, "Hessian")
    K_fd = fd_jacobian(lambda y: solver_objective(newton, y)[1], x, h)
    assert_close_matrix(0.5 * (K_fd + K_fd.T), solver_matrix(newton, x), HESSIAN_RTOL, "whole matrix")
    # energies sum to the objective the solver minimises
    assert sum(t.energy(x) for t in terms) == pytest.approx(newton.problem.energy(x), rel=SUM_RTOL)
    # defaults of the protocol
    assert tether.max_step(x, x) == 1.0 and tether.is_valid(x) and not tether.dynamic


def test_the_static_solve_with_the_toy_term_gives_the_analytic_answer():
    """Every vertex tied to its rest position moved by d, with k_v = κ m_v, under gravity g: the
    springs hold each vertex's weight at the same stretch g/κ, so the body translates rigidly,
    x = X + d + g/κ (no strain, exactly)."""
    g = np.array([0.0, -3.0, -9.81])
    scene = _bar(gravity=g)
    body = scene.body
    d, kappa = np.array([0.002, -0.001, 0.003]), 2.0e3          # m, N/(m kg)
    scene.add(Tether(np.arange(body.n_vertices), body.rest_positions + d, kappa * body.masses))
    result = scene.solve_static()
    assert result.converged
    np.testing.assert_allclose(scene.positions, body.rest_positions + d + g / kappa, rtol=0, atol=1e-12)
    assert body.elastic_energy() == pytest.approx(0.0, abs=1e-15)


class OperatorTether(Tether):
    """The recipe's optional step: the same springs offering their Hessian as an operator too
    (``H v = k_v v`` on the tied dofs), so a matrix-free Krylov solve need not assemble them."""

    def hessian_operator(self, x):
        n = 3 * self.body.n_vertices
        k = np.repeat(self.k, 3)

        def apply(v):
            y = np.zeros(n)
            y[self._dofs] = k * np.asarray(v)[self._dofs]
            return y
        return Operator(n, apply)


def test_the_toy_term_operator_is_its_assembled_hessian_and_joins_the_problem_operator():
    import scipy.sparse as sp
    from test_contract import OPERATOR_RTOL
    scene = _bar()
    body = scene.body
    tether = scene.add(OperatorTether([3, 11], body.rest_positions[[3, 11]], [40.0, 70.0]))
    newton = scene.static_solver.newton
    x = body.rest_positions + 1e-3 * np.random.default_rng(2).standard_normal(body.rest_positions.shape)
    K_t = solver_matrix(newton, x, terms=[tether])
    v = np.random.default_rng(3).standard_normal(x.size)
    assert np.abs(tether.hessian_operator(x) @ v - K_t @ v).max() <= OPERATOR_RTOL * np.abs(K_t @ v).max()
    problem = newton.problem
    _, T, active = problem.begin()
    x = body.positions
    operator = problem.hessian_operator(x, T, active)        # elasticity and the tether, matrix-free
    assert operator is not None
    upper = problem.matrix(problem.assemble(x, T, active))
    K = (upper + sp.triu(upper, 1).T).tocsr()
    w = np.random.default_rng(4).standard_normal(K.shape[0])
    assert np.abs(operator @ w - K @ w).max() <= OPERATOR_RTOL * np.abs(K @ w).max()
    problem.end_solve()
