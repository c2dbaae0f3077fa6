"""SciPy's SuperLU on the full symmetric matrix (the fallback linear solver: no extra dependency,
slower than PARDISO, and it cannot report the inertia -- Newton detects indefiniteness by the
curvature of the step instead)."""
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ...errors import SolverDivergedError
from .base import Factorization


class ScipySolver:
    """SciPy SuperLU on the full symmetric matrix."""

    name = "splu"

    @staticmethod
    def is_available() -> bool:
        return True

    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None, indefinite=False) -> Factorization:
        K = (K_upper + sp.triu(K_upper, 1).T).tocsc()
        try:
            lu = spla.splu(K, permc_spec="MMD_AT_PLUS_A")
        except RuntimeError as exc:
            raise SolverDivergedError(f"SuperLU factorisation failed: {exc}") from exc
        f = Factorization()
        f.solve = lu.solve
        return f
