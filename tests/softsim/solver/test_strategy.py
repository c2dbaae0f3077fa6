"""Step strategies (softsim.solver.strategy) are Newton's one seam for how a step is solved: a
strategy written outside the package (a Jacobi-preconditioned CG, below) plugs into Newton, the
static solver and the integrator without an edit of newton.py; per-call options change one
solve only; the registry's reuse names are presets of two strategies."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from _solver_helpers import cantilever, driven_beam, tip_deflection
from softsim.errors import SolverDivergedError
from softsim.solver import SolveOptions, StepStrategy, make_step_strategy
from softsim.solver.linear import make_linear_solver
from softsim.solver.linear.base import Factorization
from softsim.solver.strategy import DirectStrategy, PreconditionedCG, StaleNewton


class JacobiCGFactorization(Factorization):
    """K⁻¹ b by CG preconditioned with diag(K)⁻¹, to a relative residual 1e-12."""

    negative_eigenvalues = 0

    def __init__(self, K_upper):
        self.K = (K_upper + sp.triu(K_upper, 1).T).tocsr()
        self.jacobi = spla.LinearOperator(self.K.shape, matvec=lambda r, d=self.K.diagonal(): r / d)

    def solve(self, b):
        b = np.asarray(b, float)
        columns = b.reshape(len(b), -1)
        out = np.column_stack([spla.cg(self.K, c, rtol=1e-12, maxiter=20000, M=self.jacobi)[0]
                               for c in columns.T]) if columns.shape[1] else np.zeros_like(columns)
        return out.reshape(b.shape)


class JacobiCG:
    """A toy step strategy: the assembled exact Hessian, solved by Jacobi-preconditioned CG.
    It implements the whole :class:`StepStrategy` protocol and subclasses nothing."""

    name = "jacobi_cg"
    linear = None   # it factorises with no linear solver of the registry

    def __init__(self):
        self.solves = self.steps = self.begun = 0

    def begin_solve(self, problem):
        self.begun += 1

    def factorization(self, context, x, T, active, iteration):
        p = context.problem
        context.result.factorizations += 1
        self.solves += 1
        return JacobiCGFactorization(p.matrix(p.assemble(x, T, active))), False

    def recover(self, context, x, T, active, iteration, error, reused):
        raise error   # nothing stored, nothing to fall back on

    def accepted(self, step_norm, previous_step_norm, converged, reused):
        self.steps += 1

    def memory(self):
        return {"steps": np.array(self.steps)}

    def set_memory(self, memory):
        self.steps = int(memory.get("steps", 0))


def test_a_strategy_written_outside_the_package_plugs_into_newton():
    toy = JacobiCG()
    assert isinstance(toy, StepStrategy) and make_step_strategy(toy) is toy
    exact = cantilever((8, 2, 2))
    exact.solve_static()
    scene = cantilever((8, 2, 2), linear_solver=toy)
    result = scene.solve_static()
    assert result.converged and toy.begun >= 1 and toy.steps == result.iterations >= 1
    assert toy.solves == result.factorizations
    assert tip_deflection(scene) == pytest.approx(tip_deflection(exact), rel=1e-8)


def test_a_strategy_is_chosen_per_solve_by_the_options():
    toy = JacobiCG()
    scene = cantilever((6, 1, 1))
    scene.solve_static(options=SolveOptions(strategy=toy))
    assert toy.solves >= 1
    assert scene.static_solver.newton.strategy is not toy      # this solve only
    scene.body.positions = scene.body.rest_positions
    scene.solve_static(options={"strategy": "splu"})
    assert toy.solves == toy.steps                             # not used again


def test_the_integrator_steps_with_a_strategy_and_keeps_its_memory():
    from softsim.solver import ImplicitEuler
    toy = JacobiCG()
    scene = cantilever((6, 1, 1), youngs_modulus=1e6)
    integrator = ImplicitEuler(scene, 0.01, linear_solver=toy)
    integrator.step()
    integrator.step()
    assert integrator.step_strategy() is toy and toy.steps == 2
    assert int(toy.memory()["steps"]) == 2


def test_per_call_options_change_one_solve_and_leave_the_solver_as_it_was():
    scene = cantilever((6, 1, 1))
    newton = scene.static_solver.newton
    with pytest.raises(SolverDivergedError, match="did not converge in 1 iterations"):
        scene.solve_static(options={"max_iterations": 1, "load_stepping": False})
    assert newton.max_iterations == 30 and newton.regularization.mode == "auto"
    scene.body.positions = scene.body.rest_positions
    r = scene.solve_static(options={"hessian": "projected", "regularize_first_iteration": True})
    assert r.converged and r.projected_iterations == r.iterations   # every iteration projected
    assert newton.regularization.mode == "auto" and not newton.regularization.regularize_first_iteration
    with pytest.raises(TypeError, match="unknown solve option.*'max_iters'"):
        scene.solve_static(options={"max_iters": 3})
    with pytest.raises(ValueError, match="hessian must be"):
        SolveOptions(hessian="diagonal")


def test_the_registry_names_are_presets_of_two_strategies():
    assert isinstance(make_step_strategy("auto"), DirectStrategy)
    for name, cls, warp in (("stale", StaleNewton, False), ("stale_warp", StaleNewton, True),
                            ("pardiso_pcg", PreconditionedCG, False), ("warp_pcg", PreconditionedCG, True),
                            ("warp_pcg_fast", PreconditionedCG, True)):
        strategy = make_step_strategy(name)
        assert type(strategy) is cls and strategy.warp == warp and strategy.name == name
        assert make_linear_solver(name).name == name             # still a linear solver by that name
    fast = make_step_strategy("warp_pcg_fast")
    assert fast.tolerance == 1e-3 and make_step_strategy("warp_pcg").tolerance == 1e-6


def test_a_stale_strategy_steps_like_the_old_stale_solver():
    exact, _, _ = driven_beam("exact", 12, 20, 1e-9)
    stale, results, integrator = driven_beam("stale", 12, 20, 1e-9)
    assert np.abs(stale - exact).max() <= 1e-6 * np.abs(exact).max()
    assert sum(r.reused_factorizations for r in results) > 0 and integrator.strategy.rule.reuses > 0
