"""Factorisations reused across Newton iterations and time steps (softsim.solver.linear.reuse):
the stale-preconditioned CG solves to its tolerance like the direct solver, the refactorisation
rule triggers on each of its conditions, and a stale-Hessian Newton integrates the same
trajectory as exact Newton, refactorising when a step's convergence slows and when a stale step's
line search fails."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from _solver_helpers import cantilever, driven_beam, tip_deflection
from softsim.errors import SolverDivergedError
from softsim.solver import ImplicitEuler
from softsim.solver.linear import (ReuseRule, ScipySolver, StaleFactorSolver, StalePreconditionedCG,
                                   make_linear_solver)
from softsim.solver.linear.base import Factorization


def laplacian_3d(n=6, shift=0.1, seed=0):
    """Upper triangle of an SPD 3-block matrix (a 1D chain of 3-dof nodes) and its full form."""
    rng = np.random.default_rng(seed)
    m = 3 * n
    main = 2.0 + shift + 0.1 * rng.random(m)
    off = -1.0 + 0.05 * rng.random(m - 3)
    K = sp.diags([off, main, off], [-3, 0, 3]).tocsr()
    return sp.triu(K).tocsr(), K


def test_the_stale_preconditioned_cg_solution_equals_the_direct_solve_to_its_tolerance():
    solver = StalePreconditionedCG(base=ScipySolver(), tolerance=1e-10, max_cg_iterations=50)
    K0u, _ = laplacian_3d(seed=0)
    solver.factorize(K0u, pattern_id="p")                      # exact: the preconditioner
    K1u, K1 = laplacian_3d(seed=1)                             # a different matrix, same pattern
    f = solver.factorize(K1u, pattern_id="p")
    b = np.random.default_rng(2).standard_normal(K1.shape[0])
    x = f.solve(b)
    exact = spla.spsolve(K1.tocsc(), b)
    assert np.linalg.norm(K1 @ x - b) <= 1e-10 * np.linalg.norm(b)
    assert np.linalg.norm(x - exact) <= 1e-8 * np.linalg.norm(exact)
    assert 1 <= f.iterations[0] <= 50 and solver.rule.factorizations == 1 and solver.rule.reuses == 1
    X = f.solve(np.column_stack([b, -b]))                      # several right-hand sides
    assert np.allclose(X[:, 1], -x, rtol=0, atol=1e-9 * np.abs(x).max())


def test_a_slow_stale_cg_refactorises_and_solves_exactly():
    solver = StalePreconditionedCG(base=ScipySolver(), tolerance=1e-12, max_cg_iterations=1, warm_start=False)
    K0u, _ = laplacian_3d(seed=0, shift=5.0)
    solver.factorize(K0u, pattern_id="p")
    K1u, K1 = laplacian_3d(seed=1, shift=0.01)                 # far from K0: one CG iteration is not enough
    f = solver.factorize(K1u, pattern_id="p")
    b = np.ones(K1.shape[0])
    x = f.solve(b)
    assert np.linalg.norm(K1 @ x - b) <= 1e-10 * np.linalg.norm(b)
    assert f.iterations == [-1] and solver.rule.reasons["cg iterations"] == 1
    g = solver.factorize(K1u, pattern_id="p")                  # the fresh factorisation is reused next
    assert np.linalg.norm(K1 @ g.solve(b) - b) <= 1e-12 * np.linalg.norm(b) and g.iterations == [1]


def test_a_warm_started_cg_starts_from_the_last_solution_and_meets_the_same_tolerance():
    K0u, _ = laplacian_3d(seed=0)
    K1u, K1 = laplacian_3d(seed=1)
    b = np.random.default_rng(2).standard_normal(K1.shape[0])
    nearby = b + 1e-3 * np.random.default_rng(3).standard_normal(K1.shape[0])   # the next step's system
    counts = {}
    for warm in (False, True):
        solver = StalePreconditionedCG(base=ScipySolver(), tolerance=1e-8, max_cg_iterations=50, warm_start=warm)
        solver.factorize(K0u, pattern_id="p")
        solver.factorize(K1u, pattern_id="p").solve(b)
        f = solver.factorize(K1u, pattern_id="p")
        x = f.solve(nearby)
        assert np.linalg.norm(K1 @ x - nearby) <= 1e-8 * np.linalg.norm(nearby)
        counts[warm] = f.iterations[0]
    assert counts[True] < counts[False]
    # a useless guess (the solution of an unrelated right-hand side) costs nothing in accuracy:
    # the start is the best multiple of it, never worse than zero in the energy norm
    solver = StalePreconditionedCG(base=ScipySolver(), tolerance=1e-10, max_cg_iterations=50)
    solver.factorize(K0u, pattern_id="p")
    solver.factorize(K1u, pattern_id="p").solve(np.random.default_rng(4).standard_normal(K1.shape[0]))
    x = solver.factorize(K1u, pattern_id="p").solve(b)
    assert np.linalg.norm(K1 @ x - b) <= 1e-10 * np.linalg.norm(b)
    # the same system twice more: the extrapolation of two (nearly) equal solutions is (nearly) converged
    solver.factorize(K1u, pattern_id="p").solve(b)
    f = solver.factorize(K1u, pattern_id="p")
    again = f.solve(b)
    assert f.iterations[0] <= 1 and np.linalg.norm(K1 @ again - b) <= 1e-10 * np.linalg.norm(b)


class _Fact(Factorization):
    negative_eigenvalues = 0

    def solve(self, b):
        return b


def test_the_refactorisation_rule_triggers_on_each_of_its_conditions():
    rule = ReuseRule(max_contraction=0.25, max_age=3)
    assert rule.reusable("a") is None                          # nothing stored yet
    rule.store("a", _Fact())
    assert rule.reusable("a") is not None
    rule.observe(0.2, 1.0)                                     # ‖dx_k‖/‖dx_(k-1)‖ = 0.2 ≤ 0.25: keep it
    assert rule.reusable("a") is not None
    rule.observe(0.9, 1.0, converged=True)                     # met the tolerance: nothing to judge
    rule.observe(5.0, None)                                    # first iteration of a solve: nothing to judge
    assert rule.reusable("a") is not None
    assert rule.reusable("a") is None                          # age 3 reached
    rule.store("a", _Fact())
    rule.observe(0.5, 1.0)                                     # convergence slowed
    assert rule.reusable("a") is None
    rule.store("a", _Fact())
    assert rule.reusable("b") is None                          # another pattern (a fixed-set switch)
    rule.store("b", _Fact())
    rule.invalidate("line search")
    assert rule.reusable("b") is None
    rule.store("b", _Fact())
    indefinite = _Fact()
    indefinite.negative_eigenvalues = 2
    rule.store("b", indefinite)                                # never reuse an indefinite factorisation
    assert rule.reusable("b") is None
    rule.store("b", _Fact())
    assert dict(rule.reasons) == {"first": 1, "age": 1, "contraction": 1, "pattern": 1, "line search": 1,
                                  "requested": 1, "indefinite": 1}
    assert rule.factorizations == 7 and rule.reuses == 3
    with pytest.raises(ValueError, match="max_contraction"):
        ReuseRule(max_contraction=1.5)
    with pytest.raises(ValueError, match="max_age"):
        ReuseRule(max_age=0)


def test_stale_newton_integrates_the_exact_newton_trajectory_and_refactorises_when_convergence_slows():
    exact, _, _ = driven_beam("exact", 30, 20, 1e-9, kick_at=15)
    stale, results, integrator = driven_beam("stale", 30, 20, 1e-9, kick_at=15)
    assert np.abs(stale - exact).max() <= 1e-6 * np.abs(exact).max()
    rule = integrator.newton.linear.rule
    reused = sum(r.reused_factorizations for r in results)
    fresh = sum(r.factorizations for r in results)
    assert reused > 2 * fresh                                  # most iterations reuse a factorisation
    assert rule.reasons["contraction"] >= 1                    # the kick slowed the stale iterations
    assert results[15].factorizations >= 1                     # ... and the kicked step refactorised


def test_a_stale_step_whose_line_search_fails_is_redone_with_a_fresh_factorisation():
    scene = cantilever((6, 1, 1), youngs_modulus=1e6, poisson_ratio=0.3)
    integrator = ImplicitEuler(scene, 0.01, newton_iterations=10, tolerance=1e-9, linear_solver="stale")
    integrator.step()
    linear = integrator.newton.linear

    class Uphill(Factorization):               # an ascent direction: no step length decreases Φ
        negative_eigenvalues = 0

        def solve(self, b):
            return -np.asarray(b)

    offered = []

    def stale_once(pattern_id):                # the next stale factorisation is an uphill one
        offered.append(pattern_id)
        return Uphill() if len(offered) == 1 else None

    linear.stale = stale_once
    before = linear.rule.reasons["line search"]
    result = integrator.step()
    assert result.converged and linear.rule.reasons["line search"] == before + 1
    assert result.reused_factorizations == 0 and result.factorizations == result.iterations


def test_no_stale_factorisation_is_used_when_a_term_has_a_dynamic_pattern():
    from softsim.constraints import PotentialForce
    from softsim.terms import DiagonalPattern

    class Spring(PotentialForce):                              # a tether whose pattern counts as dynamic
        dynamic = True

        def attach(self, body):
            super().attach(body)
            self._dofs = np.arange(body.n_dofs)

        def energy(self, x):
            return 0.5 * 10.0 * float(np.sum((x - self.body.rest_positions) ** 2))

        def gradient(self, x):
            return self._dofs, 10.0 * (x - self.body.rest_positions).ravel()

        def pattern(self):
            return DiagonalPattern(self._dofs)

        def hessian(self, x, project=False):
            return np.full(len(self._dofs), 10.0)

    scene = cantilever((6, 1, 1), youngs_modulus=1e6, poisson_ratio=0.3)
    scene.add(Spring())
    integrator = ImplicitEuler(scene, 0.01, newton_iterations=10, tolerance=1e-9, linear_solver="stale")
    results = integrator.run(3)
    assert all(r.converged and r.reused_factorizations == 0 for r in results)


def test_the_stale_solver_is_registered_and_checks_its_settings():
    from softsim.solver.linear import available
    from softsim.solver.linear.registry import SOLVERS
    assert SOLVERS["stale"] is StaleFactorSolver and SOLVERS["pardiso_pcg"] is StalePreconditionedCG
    assert {"stale", "pardiso_pcg"} <= set(available())
    assert isinstance(make_linear_solver("stale"), StaleFactorSolver)
    assert isinstance(make_linear_solver("pardiso_pcg"), StalePreconditionedCG)
    with pytest.raises(ValueError, match="max_cg_iterations"):
        StalePreconditionedCG(max_cg_iterations=0)
    with pytest.raises(ValueError, match="tolerance"):
        StalePreconditionedCG(tolerance=2.0)


def test_a_static_solve_with_the_stale_solver_converges_to_the_same_equilibrium():
    exact = cantilever((10, 2, 2), youngs_modulus=1e6)
    exact.solve_static()
    stale = cantilever((10, 2, 2), youngs_modulus=1e6, linear_solver="stale")
    result = stale.solve_static()
    assert result.converged and result.reused_factorizations >= 0
    assert abs(tip_deflection(stale) - tip_deflection(exact)) <= 1e-7 * tip_deflection(exact)


def test_pardiso_pcg_rejects_an_indefinite_matrix_it_cannot_precondition():
    solver = StalePreconditionedCG(tolerance=1e-10, max_cg_iterations=3)
    K0u, _ = laplacian_3d(seed=0)
    solver.factorize(K0u, pattern_id="p")
    Kneg = laplacian_3d(seed=0)[1].tolil()
    Kneg[4, 4] = -5.0
    f = solver.factorize(sp.triu(Kneg.tocsr()).tocsr(), pattern_id="p")
    if make_linear_solver("auto").name == "pardiso":
        with pytest.raises(SolverDivergedError, match="not positive definite"):
            f.solve(np.ones(Kneg.shape[0]))


def test_an_unconverged_time_step_reports_what_it_factorised():
    scene = cantilever((6, 1, 1), youngs_modulus=1e6, poisson_ratio=0.3)
    exact = ImplicitEuler(scene, 0.01, newton_iterations=1, tolerance=0.0, accuracy=0.0)
    with pytest.warns(UserWarning, match="missed the accuracy"):
        result = exact.step()                                 # one iteration, accepted unconverged
    assert not result.converged and result.iterations == 1
    assert result.factorizations == 1 and result.reused_factorizations == 0


def test_the_warm_start_extrapolates_the_last_solutions_by_a_cubic():
    """Solutions that are a cubic in the step index (a smooth trajectory) are predicted by the
    default warm start (order 3) to round-off, so CG starts at the solution; a linear
    extrapolation (``warm_start=1``) is off by the curvature and iterates. Both meet the
    tolerance."""
    K0u, _ = laplacian_3d(seed=0)   # the preconditioner: another matrix's factorisation
    Ku, K = laplacian_3d(seed=1)
    rng = np.random.default_rng(5)
    a, b, c, d = (rng.standard_normal(K.shape[0]) for _ in range(4))
    solutions = [a + 0.01 * (k * b + k ** 2 * c + k ** 3 * d) for k in range(6)]   # small steps
    iterations, errors = {}, {}
    for name, order in (("cubic", True), ("linear", 1)):
        solver = StalePreconditionedCG(base=ScipySolver(), tolerance=1e-10, max_cg_iterations=200, warm_start=order)
        solver.factorize(K0u, pattern_id="p")
        for x in solutions[:-1]:
            y = solver.factorize(Ku, pattern_id="p").solve(K @ x)
            assert np.linalg.norm(K @ y - K @ x) <= 1e-10 * np.linalg.norm(K @ x)
        errors[name] = np.linalg.norm(solver._guess(("p", 0)) - solutions[-1]) / np.linalg.norm(solutions[-1])
        f = solver.factorize(Ku, pattern_id="p")
        f.solve(K @ solutions[-1])
        iterations[name] = f.iterations[0]
    assert errors["cubic"] < 1e-8 and errors["linear"] > 1e-2
    assert iterations["cubic"] <= 1 < iterations["linear"]
    with pytest.raises(ValueError, match="extrapolation order"):
        StalePreconditionedCG(base=ScipySolver(), warm_start=-1)
