"""CG preconditioned by algebraic multigrid (softsim.solver.linear.amg): the solution equals the
direct solve to the stated tolerance on a real stiffness matrix, the hierarchy is kept for later
matrices and rebuilt when a solve needs many more iterations, and a matrix it cannot
precondition is reported the way Newton's regulariser reads it."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from _solver_helpers import cantilever
from softsim.solver.linear import AMGSolver, make_linear_solver

pytest.importorskip("pyamg")


def beam_stiffness(cells=(12, 2, 2), inertia=1e4):
    """Upper triangle of a clamped beam's free-dof stiffness plus a mass shift (as an implicit
    step's matrix), N/m."""
    scene = cantilever(cells, youngs_modulus=1e6, poisson_ratio=0.3)
    newton = scene.static_solver.newton
    p = newton.problem
    p.begin()
    data = p.assemble(scene.body.positions, np.zeros(0), np.zeros(0, bool))
    K = p.matrix(data)
    mass = np.repeat(scene.body.masses, 3)[p.pattern.free]
    return (K + sp.diags(inertia * mass)).tocsr()


def test_the_amg_cg_solution_equals_the_direct_solve_to_the_stated_tolerance():
    Ku = beam_stiffness()
    K = (Ku + sp.triu(Ku, 1).T).tocsc()
    b = np.random.default_rng(0).standard_normal(K.shape[0])
    solver = AMGSolver(tolerance=1e-10)
    f = solver.factorize(Ku, pattern_id="beam")
    x = f.solve(b)
    exact = spla.spsolve(K, b)
    assert np.linalg.norm(K @ x - b) <= 1e-10 * np.linalg.norm(b)
    assert np.linalg.norm(x - exact) <= 1e-7 * np.linalg.norm(exact)
    assert f.iterations[0] >= 1 and solver.builds == 1
    X = f.solve(np.column_stack([b, 3 * b]))
    assert np.allclose(X[:, 1], 3 * x, rtol=0, atol=1e-8 * np.abs(x).max())


def test_the_hierarchy_is_reused_and_rebuilt_when_iterations_grow():
    Ku = beam_stiffness(inertia=1e4)
    b = np.ones(Ku.shape[0])
    solver = AMGSolver(tolerance=1e-8, rebuild_factor=1.2)
    first = solver.factorize(Ku, pattern_id="beam")
    first.solve(b)                                               # the reference iteration count
    stiff = beam_stiffness(inertia=1e-2)                       # much less mass: a harder matrix
    f = solver.factorize(stiff, pattern_id="beam")              # the old hierarchy, reused
    assert solver.builds == 1
    f.solve(b)
    assert f.iterations[0] > 1.2 * first.iterations[0]          # it needed more iterations ...
    solver.factorize(stiff, pattern_id="beam")                  # ... so the next matrix rebuilds
    assert solver.builds == 2


def test_a_non_positive_diagonal_is_reported_as_indefinite():
    Ku = beam_stiffness().tolil()
    Ku[0, 0] = -1.0
    f = AMGSolver().factorize(Ku.tocsr(), pattern_id="bad")
    assert f.indefinite and f.solve is None


def test_amg_is_in_the_registry():
    assert isinstance(make_linear_solver("amg"), AMGSolver)
    with pytest.raises(ValueError, match="tolerance"):
        AMGSolver(tolerance=0.0)
