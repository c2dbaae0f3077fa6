"""Conjugate gradients on the current matrix, preconditioned by a stored factorisation.

The pieces of :class:`~.krylov.PreconditionedCG`: the CG loop (:func:`pcg`), K as an operator
from its upper triangle (:class:`SymmetricOperator`, :class:`SymmetricPattern`) and the
factorisation object whose ``solve`` runs CG (:class:`PCGFactorization`).
"""
import numpy as np
import scipy.sparse as sp

from ...errors import IndefiniteMatrixError
from ..linear.base import Factorization


class SymmetricOperator:
    """y = K x from the upper triangle U of K: U x + Uᵀ x − diag(U) x (no full matrix built)."""

    def __init__(self, K_upper):
        self.U = K_upper
        self.Ut = K_upper.T.tocsr()
        self.diag = K_upper.diagonal()

    def __matmul__(self, x):
        return self.U @ x + self.Ut @ x - self.diag * x


class SymmetricPattern:
    """The full symmetric CSR pattern of an upper-triangle pattern, built once per pattern: the
    full matrix of new upper values is then one gather (``operator``), and y = K x one CSR
    product instead of a transpose per call."""

    def __init__(self, K_upper):
        U = K_upper.tocsr()
        n = U.shape[0]
        rows = np.repeat(np.arange(n), np.diff(U.indptr))
        cols = U.indices
        off = rows != cols
        slot = np.arange(U.nnz)
        r = np.concatenate([rows, cols[off]])
        c = np.concatenate([cols, rows[off]])
        order = np.lexsort((c, r))
        self.gather = np.concatenate([slot, slot[off]])[order]
        self.indices = c[order].astype(U.indices.dtype)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=n))]).astype(U.indptr.dtype)
        self.shape, self.nnz = U.shape, U.nnz
        self._upper_indices = U.indices.copy()

    def matches(self, K_upper) -> bool:
        return K_upper.shape == self.shape and K_upper.nnz == self.nnz and \
            np.array_equal(K_upper.indices, self._upper_indices)

    def operator(self, K_upper) -> sp.csr_matrix:
        """The full symmetric matrix whose upper triangle is ``K_upper`` (same pattern)."""
        return sp.csr_matrix((K_upper.data[self.gather], self.indices, self.indptr), shape=self.shape)


class PCGFactorization(Factorization):
    """CG on K, preconditioned by a stored factorisation; an exact factorisation of K when CG
    does not converge within the solver's ``max_cg_iterations``."""

    negative_eigenvalues = 0

    def __init__(self, solver, K_upper, preconditioner, pattern_id, operator=None, assemble=None, fresh=False):
        self._solver, self._K, self._M, self._pattern_id = solver, K_upper, preconditioner, pattern_id
        self._fresh = fresh         # the preconditioner is K's own (single-precision) factorisation
        self._assemble = assemble   # makes K_upper when a matrix-free solve must refactorise
        self._A = solver._operator(K_upper, pattern_id) if operator is None else operator
        self.iterations = []

    def _matrix(self):
        if self._K is None:
            self._K = self._assemble()
        return self._K

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        if b.ndim == 2:
            return np.column_stack([self._solve(b[:, j], j) for j in range(b.shape[1])]) if b.shape[1] else \
                np.zeros((b.shape[0], 0))
        return self._solve(b, 0)

    def _solve(self, b, column):
        s = self._solver
        key = (portable(self._pattern_id), column)
        x = pcg(self._A, self._M.solve, b, s.tolerance, s.max_cg_iterations, s._guess(key))
        if x is None and self._fresh:   # not even K's own rounded factorisation: solve exactly
            y = s._exact_solver().factorize(self._matrix(), ("exact", self._pattern_id)).solve(b)
            self.iterations.append(-1)
            s._remember(key, y)
            return y
        if x is None:   # too slow (or a direction of non-positive curvature): refactorise now
            s.rule.invalidate("cg iterations")
            fresh = s.factorize(self._matrix(), self._pattern_id)
            if fresh.indefinite:
                raise IndefiniteMatrixError(f"{s.name}: the matrix is not positive definite (its stale "
                                            "preconditioner hid it)")
            self._M = fresh._M if isinstance(fresh, PCGFactorization) else fresh   # the factorisation itself
            self.iterations.append(-1)
            y = fresh.solve(b)
            s._remember(key, y)
            return y
        self.iterations.append(x[1])
        s.cg_iterations += x[1]
        s._remember(key, x[0])
        return x[0]


def pcg(A, precondition, b, tolerance, max_iterations, guess=None):
    """Preconditioned CG to ‖b − A x‖ ≤ tolerance ‖b‖: (x, iterations), or None when it needs
    more than ``max_iterations`` or meets non-positive curvature.

    From x = 0, or from the best multiple of ``guess`` (an earlier solution): x₀ = α d with
    α = dᵀb / dᵀA d, the point of the line through d closest to the solution in the energy norm
    (so the start is never worse than x = 0 in that norm; one extra product)."""
    bnorm = float(np.linalg.norm(b))
    if bnorm == 0.0:
        return np.zeros_like(b), 0
    x = np.zeros_like(b)
    r = b.copy()
    if guess is not None and guess.shape == b.shape:
        Ad = A @ guess
        dAd = float(guess @ Ad)
        if dAd > 0.0:
            alpha = float(guess @ b) / dAd
            x = alpha * guess
            r -= alpha * Ad
            if float(np.linalg.norm(r)) <= tolerance * bnorm:
                return x, 0
    z = precondition(r)
    p = z.copy()
    rz = float(r @ z)
    for it in range(1, max_iterations + 1):
        q = A @ p
        pq = float(p @ q)
        if not pq > 0.0:
            return None
        alpha = rz / pq
        x += alpha * p
        r -= alpha * q
        if float(np.linalg.norm(r)) <= tolerance * bnorm:
            return x, it
        z = precondition(r)
        rz_new = float(r @ z)
        p *= rz_new / rz
        p += z
        rz = rz_new
    return None


def portable(pattern_id):
    """The part of a pattern id that is the same in another process (the free-dof mask bytes of
    :class:`~softsim.solver.assembly.ReducedPattern` ids), else the id itself."""
    if isinstance(pattern_id, tuple) and len(pattern_id) == 2 and isinstance(pattern_id[1], bytes):
        return pattern_id[1]
    return pattern_id
