"""The interface every linear solver of the Newton systems K dx = b implements.

K is symmetric and given as its upper triangle in CSR (``scipy.sparse.csr_matrix``); a solver
object turns it into a :class:`Factorization` with ``factorize(K_upper, pattern_id=None,
indefinite=False)``. ``pattern_id`` names the sparsity pattern, so a solver may keep per-pattern
work (PARDISO's symbolic analysis, CG's workspaces) between calls. ``indefinite=True`` asks for a
factorisation that also solves indefinite systems and reports their inertia where the solver can.

Indefiniteness is signalled the way PARDISO's Cholesky does, and the way the Newton regulariser
(:mod:`softsim.solver.newton`) reads it:

- ``solve is None``: the positive-definite factorisation failed (a non-positive pivot); no solve
  is available and ``negative_eigenvalues = -1`` (at least one, count unknown);
- ``negative_eigenvalues > 0``: the number of negative eigenvalues (exact where the solver knows
  the inertia, a lower bound otherwise);
- ``negative_eigenvalues == 0``: positive definite;
- ``negative_eigenvalues is None``: the solver cannot tell (SuperLU); Newton then checks the
  curvature of the step instead.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import scipy.sparse as sp


class Factorization:
    """Result of :meth:`LinearSolver.factorize`: ``solve(b)`` and ``negative_eigenvalues`` (or None).

    ``solve(b)`` takes a right-hand side of shape (n,) or (n, k) and returns the solution of the
    same shape. See the module docstring for what ``solve is None`` and ``negative_eigenvalues``
    mean.
    """

    negative_eigenvalues = None

    def solve(self, b):
        raise NotImplementedError

    @property
    def indefinite(self) -> bool:
        """Whether the factorisation reports K as not positive definite (no solve, or negative
        eigenvalues) -- the test the Newton regulariser applies before it shifts or pivots."""
        return self.solve is None or (self.negative_eigenvalues or 0) > 0


@runtime_checkable
class LinearSolver(Protocol):
    """What :func:`~softsim.solver.linear.make_linear_solver` returns.

    Attributes
    ----------
    name : str
        The registry name.
    """

    name: str

    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None, indefinite: bool = False) -> Factorization:
        ...
