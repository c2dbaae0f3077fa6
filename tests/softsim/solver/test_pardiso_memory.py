"""A failed PARDISO Cholesky (indefinite matrix) must not leak its factorisation."""
import os

import numpy as np
import pytest
import scipy.sparse as sp

pytest.importorskip("pypardiso")

from softsim.solver.linear import PardisoSolver  # noqa: E402


def _rss_mb():
    with open(f"/proc/{os.getpid()}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs Linux /proc")
def test_repeated_indefinite_factorisations_do_not_grow_memory():
    n = 3000
    rng = np.random.default_rng(0)
    A = sp.random(n, n, density=5e-3, random_state=rng)
    K = (A + A.T + sp.diags(np.full(n, 10.0))).tocsr()
    K_indefinite = sp.triu(K - sp.diags(np.full(n, 30.0))).tocsr()
    K_indefinite.sort_indices()
    solver = PardisoSolver()
    for _ in range(20):  # warm up allocator pools
        assert solver.factorize(K_indefinite, "p").solve is None
    before = _rss_mb()
    for _ in range(120):   # the factor takes ~28 MB: leaking even 1 MB of it per try grows the process by 120 MB
        f = solver.factorize(K_indefinite, "p")
        assert f.solve is None and f.negative_eigenvalues == -1
    assert _rss_mb() - before < 50, "failed factorisations leak memory"
