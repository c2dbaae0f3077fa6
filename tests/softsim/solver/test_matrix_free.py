"""Matrix-free Newton systems: the Hessian operator of a problem equals its assembled matrix, a
preconditioned CG solver given the operator assembles K only for a fresh factorisation, and a
single-precision PARDISO factorisation serves as a preconditioner whose solves still meet the
tolerance."""
import numpy as np
import pytest
import scipy.sparse as sp

from _solver_helpers import cantilever, driven_beam
from softsim.solver import ImplicitEuler
from softsim.solver.linear import StalePreconditionedCG
from softsim.solver.linear.pardiso import PardisoSolver
from softsim.solver.linear.reuse import WarpedPreconditionedCG
from softsim.terms import Term
from softsim.terms.pattern import DiagonalPattern

needs_pardiso = pytest.mark.skipif(not PardisoSolver.is_available(), reason="PARDISO (MKL) not available")


def _moving_step():
    """A damped beam one step into its motion, at the start of the next step's solve."""
    scene = cantilever((6, 2, 2), youngs_modulus=1e6, poisson_ratio=0.3)
    integrator = ImplicitEuler(scene, 0.01, rayleigh_mass=0.1, rayleigh_stiffness=0.01)
    integrator.step()
    newton = integrator.newton
    x_n = scene.body.positions
    integrator._inertia.set_step(x_n, integrator.velocities, integrator.dt, integrator.rayleigh_mass)
    integrator._damping.set_step(x_n, integrator.rayleigh_stiffness / integrator.dt)
    problem = newton.problem
    u, T, active = problem.begin()
    scene.body.displacements = u + 1e-4 * np.random.default_rng(0).standard_normal(u.shape)   # off x_n
    return problem, scene.body.positions, T, active


def test_the_hessian_operator_equals_the_assembled_matrix_on_the_free_dofs():
    problem, x, T, active = _moving_step()
    operator = problem.hessian_operator(x, T, active)
    assert operator is not None
    upper = problem.matrix(problem.assemble(x, T, active))
    K = (upper + sp.triu(upper, 1).T).tocsr()
    v = np.random.default_rng(1).standard_normal(K.shape[0])
    assert np.abs(operator @ v - K @ v).max() <= 1e-11 * np.abs(K @ v).max()
    assert operator.products == 1


class _AssembledOnly(Term):
    """A term with a Hessian but no product: the operator must not be offered."""

    def energy(self, x):
        return 0.0

    def gradient(self, x):
        return np.arange(3), np.zeros(3)

    def pattern(self):
        return DiagonalPattern(np.arange(3))

    def hessian(self, x, project=False):
        return np.ones(3)


def test_no_operator_is_offered_when_a_term_can_only_be_assembled():
    problem, x, T, active = _moving_step()
    problem.extra_terms = problem.extra_terms + [_AssembledOnly()]
    problem.begin()
    assert problem.hessian_operator(x, T, active) is None


@needs_pardiso
def test_a_matrix_free_warp_pcg_assembles_only_for_fresh_factorisations_and_takes_the_same_steps():
    paths, counts = {}, {}
    for matrix_free in (True, False):
        path, results, integrator = driven_beam(WarpedPreconditionedCG(tolerance=1e-8, matrix_free=matrix_free),
                                                20, 1, 0.0, kick_at=10)
        paths[matrix_free] = path
        counts[matrix_free] = integrator.newton.linear.rule.factorizations
        if matrix_free:
            calls = []
            problem = integrator.newton.problem
            assemble = problem.assemble
            problem.assemble = lambda *a, **k: calls.append(1) or assemble(*a, **k)
            before = integrator.newton.linear.rule.factorizations
            for _ in range(5):
                integrator.step()
            assert len(calls) == integrator.newton.linear.rule.factorizations - before
    assert np.abs(paths[True] - paths[False]).max() <= 1e-6 * np.abs(paths[False]).max()


def _system(seed):
    """(upper triangle, full matrix, a right-hand side) of a moving beam's Newton system."""
    problem, x, T, active = _moving_step()
    upper = problem.matrix(problem.assemble(x, T, active))
    return upper, (upper + sp.triu(upper, 1).T).tocsr(), np.random.default_rng(seed).standard_normal(upper.shape[0])


@needs_pardiso
def test_a_single_precision_factorisation_is_rough_but_preconditions_solves_to_the_tolerance():
    upper, K, b = _system(2)
    rough = PardisoSolver(precision="single").factorize(upper, "p").solve(b)
    residual = np.linalg.norm(K @ rough - b) / np.linalg.norm(b)
    assert 1e-9 < residual < 0.5                           # float32: not a direct solve
    solver = StalePreconditionedCG(tolerance=1e-10, precision="single")
    fresh = solver.factorize(upper, "p")                   # fresh: CG on K with its own rough factor
    x1 = fresh.solve(b)
    assert np.linalg.norm(K @ x1 - b) <= 1e-10 * np.linalg.norm(b) and fresh.iterations[0] >= 1
    with pytest.raises(ValueError, match="precision"):
        PardisoSolver(precision="half")


@needs_pardiso
def test_a_solve_that_cg_cannot_finish_with_a_fresh_rough_factor_is_solved_exactly():
    upper, K, b = _system(3)
    solver = StalePreconditionedCG(tolerance=1e-15, max_cg_iterations=1, precision="single")
    fact = solver.factorize(upper, "p")
    y = fact.solve(b)
    assert fact.iterations == [-1] and np.linalg.norm(K @ y - b) <= 1e-9 * np.linalg.norm(b)


@needs_pardiso
def test_warp_pcg_in_single_precision_takes_the_exact_one_iteration_step():
    exact, _, _ = driven_beam("exact", 20, 1, 0.0, kick_at=10)
    path, results, integrator = driven_beam(WarpedPreconditionedCG(tolerance=1e-8, precision="single"),
                                            20, 1, 0.0, kick_at=10)
    assert np.abs(path - exact).max() <= 1e-6 * np.abs(exact).max()
    assert integrator.newton.linear.rule.reuses >= 10


def test_the_fast_dynamics_step_is_a_registered_name():
    from softsim.solver.linear import available, make_linear_solver
    from softsim.solver.strategy import PreconditionedCG
    solver = make_linear_solver("warp_pcg_fast")
    assert isinstance(solver, PreconditionedCG) and solver.warp and solver.name == "warp_pcg_fast"   # a preset
    assert solver.tolerance == 1e-3 and solver.warm_start and solver.matrix_free
    assert solver.preconditions_only == PardisoSolver.is_available()   # float32 PARDISO where MKL loads
    assert "warp_pcg_fast" in available()
