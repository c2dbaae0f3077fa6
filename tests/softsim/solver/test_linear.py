"""The linear-solver package: every registered solver solves an SPD system, reports an indefinite
matrix the way the Newton regulariser reads it (``Factorization.indefinite``), the registry gives
clear errors, and the old import paths still work."""
import importlib
import sys

import numpy as np
import pytest
import scipy.sparse as sp

from softsim.errors import SolverDivergedError
from softsim.solver.linear import (CGSolver, Factorization, LinearSolver, PardisoSolver, ScipySolver, available,
                                   make_linear_solver, register_linear_solver, unregister_linear_solver)
from softsim.solver.linear.registry import SOLVERS


def spd_system(n=30, seed=0):
    """A sparse SPD matrix (3×3-block tridiagonal, like a chain of springs plus mass) as its upper
    triangle, and a right-hand side."""
    rng = np.random.default_rng(seed)
    main = 4.0 + rng.random(n)
    off = -1.0 + 0.2 * rng.random(n - 1)
    K = sp.diags([off, main, off], [-1, 0, 1]).tocsr()
    return K, sp.triu(K).tocsr(), rng.standard_normal(n)


def indefinite_upper(n=30):
    """Upper triangle of a symmetric matrix with exactly one negative eigenvalue (and a negative
    diagonal entry)."""
    K, _, _ = spd_system(n)
    K = K.tolil()
    K[n // 2, n // 2] = -3.0
    return sp.triu(K.tocsr()).tocsr()


def solver_options(name):
    # iterative solvers asked for the tolerance the test checks (their defaults are looser)
    return {"cg": dict(tolerance=1e-13), "warp_pcg_fast": dict(tolerance=1e-12)}.get(name, {})


@pytest.mark.parametrize("name", available())
def test_every_available_solver_solves_a_small_spd_system_to_1e_10(name):
    K, K_upper, b = spd_system()
    solver = SOLVERS[name](**solver_options(name))
    assert isinstance(solver, LinearSolver) and solver.name == name
    f = solver.factorize(K_upper, pattern_id=("test", name))
    assert isinstance(f, Factorization) and not f.indefinite
    x = f.solve(b)
    assert np.linalg.norm(K @ x - b) <= 1e-10 * np.linalg.norm(b)
    B = np.column_stack([b, 2 * b])  # several right-hand sides at once
    X = f.solve(B)
    assert X.shape == B.shape and np.linalg.norm(K @ X - B) <= 1e-10 * np.linalg.norm(B)


@pytest.mark.skipif("pardiso" not in available(), reason="MKL PARDISO not available")
def test_pardiso_reports_an_indefinite_matrix_as_the_newton_regulariser_expects():
    solver = PardisoSolver()
    Ku = indefinite_upper()
    f = solver.factorize(Ku, pattern_id="indef")
    assert f.indefinite and f.solve is None and f.negative_eigenvalues == -1   # Cholesky failed
    g = solver.factorize(Ku, pattern_id="indef", indefinite=True)               # Bunch-Kaufman
    assert g.indefinite and g.negative_eigenvalues == 1 and g.solve is not None
    # and the SPD factorisation of the same pattern works again afterwards
    _, K_upper, b = spd_system()
    assert not solver.factorize(K_upper, pattern_id="indef").indefinite


def test_cg_reports_a_non_positive_diagonal_and_negative_curvature():
    f = CGSolver().factorize(indefinite_upper(), pattern_id="indef")
    assert f.indefinite and f.negative_eigenvalues == 1
    # positive diagonal but indefinite: CG flags the curvature while solving
    Ku = sp.triu(sp.csr_matrix(np.array([[1.0, 2.0], [2.0, 1.0]]))).tocsr()
    f = CGSolver(preconditioner="jacobi").factorize(Ku, pattern_id="indef2")
    f.solve(np.array([1.0, -1.0]))
    assert f.negative_curvature


def test_superlu_cannot_report_the_inertia_so_newton_checks_the_curvature():
    f = ScipySolver().factorize(indefinite_upper())
    assert f.negative_eigenvalues is None and not f.indefinite and f.solve is not None


def test_auto_prefers_pardiso_and_scipy_is_an_alias_of_splu():
    assert make_linear_solver("auto").name == ("pardiso" if "pardiso" in available() else "splu")
    assert make_linear_solver("scipy").name == "splu"


def test_an_unknown_name_lists_the_registered_solvers():
    with pytest.raises(ValueError, match=r"unknown linear solver 'umfpack'.*'pardiso', 'splu', 'cg'"):
        make_linear_solver("umfpack")


def test_a_registered_solver_is_built_by_name_and_listed():
    class Dense:
        name = "dense"

        def factorize(self, K_upper, pattern_id=None, indefinite=False):
            K = (K_upper + sp.triu(K_upper, 1).T).toarray()
            f = Factorization()
            f.solve = lambda b: np.linalg.solve(K, b)
            f.negative_eigenvalues = int((np.linalg.eigvalsh(K) < 0).sum())
            return f

    register_linear_solver("dense", Dense)
    try:
        assert "dense" in available() and isinstance(make_linear_solver("dense"), Dense)
        with pytest.raises(ValueError, match="already registered"):
            register_linear_solver("dense", Dense)
        assert make_linear_solver("dense").factorize(indefinite_upper()).indefinite
    finally:
        unregister_linear_solver("dense")
    assert "dense" not in available()


def test_failed_factorisation_raises_solver_diverged():
    singular = sp.csr_matrix((3, 3))
    with pytest.raises(SolverDivergedError, match="SuperLU"):
        ScipySolver().factorize(singular)


def test_the_solver_package_exports_the_registry_and_the_old_cg_path_is_gone():
    from softsim.solver import make_linear_solver as exported
    assert exported is make_linear_solver
    sys.modules.pop("softsim.solver.cg", None)
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("softsim.solver.cg")   # removed after its one release: softsim.solver.linear.cg
    from softsim.solver.linear.cg import CGSolver as moved
    assert moved is CGSolver
