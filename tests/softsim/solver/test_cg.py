"""Taichi PCG (linear_solver="cg"): solves the Newton systems of a real stiffness matrix to its
tolerance, reuses its workspace per pattern, flags non-positive curvature, and a static solve with
it reaches the same equilibrium as the direct solver."""
import numpy as np
import pytest
import scipy.sparse as sp

from _solver_helpers import cantilever
from softsim.solver import make_linear_solver
from softsim.solver.assembly import StiffnessAssembler
from softsim.solver.linear.cg import CGSolver


def stiffness(scene):
    """Upper-triangular free-dof stiffness of a clamped beam, and its pattern id."""
    body = scene.body
    assembler = StiffnessAssembler(body)
    free = np.ones(body.n_dofs, bool)
    free[(3 * scene.clamp.vertices[:, None] + np.arange(3)).ravel()] = False
    pattern = assembler.reduced(free)
    body.compute_element_hessians()
    return pattern.matrix(assembler.element_data()), pattern.id


@pytest.mark.parametrize("preconditioner", ["block_jacobi", "jacobi"])
def test_cg_solves_to_its_tolerance(preconditioner):
    K, pid = stiffness(cantilever((10, 2, 2)))
    full = (K + sp.triu(K, 1).T).tocsr()
    b = np.random.default_rng(0).standard_normal(K.shape[0])
    solver = CGSolver(tolerance=1e-8, preconditioner=preconditioner)
    fact = solver.factorize(K, pid)
    x = fact.solve(b)
    assert np.linalg.norm(full @ x - b) <= 1.01e-8 * np.linalg.norm(b)
    assert fact.iterations[0] > 10
    X = fact.solve(np.column_stack([b, -2 * b]))   # several right-hand sides (Schur complement)
    assert np.allclose(X[:, 1], -2 * x, rtol=1e-6, atol=1e-12 * np.abs(x).max())
    assert solver.factorize(K, pid).__class__ is fact.__class__ and len(solver._workspaces) == 1


def test_block_jacobi_needs_fewer_iterations_than_jacobi():
    K, pid = stiffness(cantilever((10, 2, 2), poisson_ratio=0.45))
    b = np.random.default_rng(1).standard_normal(K.shape[0])
    its = {p: CGSolver(1e-8, preconditioner=p).factorize(K, pid) for p in ("jacobi", "block_jacobi")}
    for f in its.values():
        f.solve(b)
    assert its["block_jacobi"].iterations[0] < its["jacobi"].iterations[0]


def test_cg_flags_non_positive_curvature():
    A = sp.csr_matrix(np.diag([2.0, 1.0, -1.0, 3.0, 1.0, 1.0]))
    fact = CGSolver(1e-10, preconditioner="jacobi").factorize(sp.triu(A).tocsr(), "indefinite")
    assert fact.negative_eigenvalues == 1       # a negative diagonal entry: not positive definite
    B = sp.csr_matrix(np.array([[1.0, 2.0], [2.0, 1.0]]))  # positive diagonal, eigenvalues 3, −1
    fact = CGSolver(1e-10, preconditioner="jacobi").factorize(sp.triu(B).tocsr(), "indefinite2")
    x = fact.solve(np.array([1.0, -1.0]))
    assert fact.negative_curvature and np.all(np.isfinite(x))


def test_static_solve_with_cg_matches_direct():
    direct = cantilever((10, 2, 2), youngs_modulus=1e6, poisson_ratio=0.3)
    direct.solve_static()
    iterative = cantilever((10, 2, 2), youngs_modulus=1e6, poisson_ratio=0.3, linear_solver="cg")
    result = iterative.solve_static()
    assert result.converged
    sag = np.abs(direct.displacements).max()
    assert np.abs(iterative.body.positions - direct.body.positions).max() < 1e-6 * sag
    assert make_linear_solver("cg").name == "cg"
