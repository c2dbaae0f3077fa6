"""Intel MKL PARDISO through pypardiso (the default linear solver where MKL is available).

The symbolic analysis (phase 11) runs once per sparsity pattern and is reused; each Newton
iteration only refactorises (phase 22). The Cholesky factorisation fails on an indefinite
matrix, so indefiniteness is detected for free.
"""
import os

import numpy as np
import scipy.sparse as sp

from ...errors import SolverDivergedError
from .base import Factorization


def _point_pypardiso_at_mkl():
    """Set ``$PYPARDISO_MKL_RT`` to the MKL runtime of this environment if it lies where pip puts
    it (``sys.prefix/lib``). Without it pypardiso searches the whole environment for the library
    (a recursive glob, 0.2-0.5 s) at its import and again at every solver it makes; worker
    processes inherit the variable."""
    if os.environ.get("PYPARDISO_MKL_RT"):
        return
    import ctypes
    import glob
    import sys

    for pattern in ("lib/libmkl_rt.so*", "lib/libmkl_rt*.dylib", "Library/bin/mkl_rt*.dll"):
        for path in sorted(glob.glob(os.path.join(sys.prefix, pattern)), key=len):
            try:
                ctypes.CDLL(path)
            except OSError:
                continue
            os.environ["PYPARDISO_MKL_RT"] = path
            return


def _set_mkl_threads(libmkl):
    """MKL threads for PARDISO: ``$SOFTSIM_MKL_THREADS``, default 1. One thread keeps the
    factorisation bit-reproducible and leaves the cores to Taichi and to parallel workers (data
    collection runs one process per core); on these 2 cores, two MKL pools fighting Taichi's
    threads were measured slower."""
    try:
        libmkl.MKL_Set_Num_Threads(int(os.environ.get("SOFTSIM_MKL_THREADS", "1")))
    except AttributeError:
        pass


class PardisoSolver:
    """MKL PARDISO with symbolic analysis reused per sparsity pattern.

    Factorises in SPD mode (Cholesky, mtype 2), which is the fastest and doubles as the test
    for indefiniteness: PARDISO reports a non-positive pivot (error −4), and the factorisation
    is then returned with ``negative_eigenvalues = -1`` (unknown count, at least one) and no
    solve. ``indefinite=True`` uses Bunch–Kaufman (mtype −2) instead, which solves indefinite
    systems and reports the exact inertia.

    Parameters
    ----------
    precision : {"double", "single"}
        ``"single"``: factorise and solve in float32 (PARDISO's ``iparm(28) = 1``): about half
        the factorisation time and a third of the solve time of float64 (memory traffic), but
        solutions only to about 1e-7 × cond(K) (measured 6e-2 relative residual on the 19k-tet
        beam of ``bench_dynamics.py``) -- a preconditioner (``pardiso_pcg``, ``warp_pcg``), not a
        direct solver.
    """

    name = "pardiso"

    @staticmethod
    def is_available() -> bool:
        """Whether pypardiso and an MKL runtime can be loaded here."""
        _point_pypardiso_at_mkl()
        try:
            import pypardiso  # noqa: F401
        except (ImportError, OSError):
            return False
        return True

    def __init__(self, precision="double"):
        _point_pypardiso_at_mkl()
        import pypardiso  # noqa: F401  (raises ImportError where MKL is missing)
        from pypardiso.pardiso_wrapper import PyPardisoError, PyPardisoSolver
        if precision not in ("double", "single"):
            raise ValueError(f"precision must be 'double' or 'single', got {precision!r}")
        self._cls, self._error = PyPardisoSolver, PyPardisoError
        self.precision = precision
        self._solvers = {}
        self._indices = {}   # pattern -> 1-based int32 (ia, ja) of the single-precision calls

    def _solver(self, K, pattern_id, mtype):
        key = (pattern_id, mtype)
        solver = self._solvers.get(key)
        if solver is None:
            solver = self._cls(mtype=mtype)
            # pypardiso searches the whole environment for mkl_rt on every construction unless
            # told where it is; remember the library found the first time.
            os.environ.setdefault("PYPARDISO_MKL_RT", solver.libmkl._name)
            _set_mkl_threads(solver.libmkl)
            solver.set_iparm(1, 1)        # use the settings below, not PARDISO's defaults (which
            solver.set_iparm(2, 2)        # add 2 iterative-refinement steps to every solve); METIS
            if mtype == -2:
                solver.set_iparm(10, 8)   # pivot perturbation 1e-8
                solver.set_iparm(21, 1)   # Bunch-Kaufman 1x1 and 2x2 pivoting
            solver._check_A(K)
            if self.precision == "single":
                solver.set_iparm(28, 1)   # float32 arrays and arithmetic
                self._indices[key] = ((K.indptr + 1).astype(np.int32), (K.indices + 1).astype(np.int32))
            self._call(solver, key, 11, K, np.zeros((K.shape[0], 1)))
            self._solvers[key] = solver
        return solver

    def _call(self, solver, key, phase, K, b, data=None):
        """One PARDISO phase on K and right-hand sides b: pypardiso's call in double precision,
        a direct call with float32 arrays in single precision (``data``: K's values in float32,
        converted once per factorisation)."""
        solver.set_phase(phase)
        if self.precision == "double":
            return solver._call_pardiso(K, b)
        import ctypes
        ia, ja = self._indices[key]
        if data is None:
            data = np.ascontiguousarray(K.data, dtype=np.float32)
        b32 = np.asfortranarray(b, dtype=np.float32)
        x = np.zeros_like(b32)
        error = ctypes.c_int32(0)
        i32, f32 = ctypes.POINTER(ctypes.c_int32), ctypes.POINTER(ctypes.c_float)
        solver._mkl_pardiso(solver.pt.ctypes.data_as(ctypes.POINTER(solver._pt_type[0])),
                            ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(1)),
                            ctypes.byref(ctypes.c_int32(solver.mtype)), ctypes.byref(ctypes.c_int32(phase)),
                            ctypes.byref(ctypes.c_int32(K.shape[0])), data.ctypes.data_as(f32),
                            ia.ctypes.data_as(i32), ja.ctypes.data_as(i32), solver.perm.ctypes.data_as(i32),
                            ctypes.byref(ctypes.c_int32(1 if b32.ndim == 1 else b32.shape[1])),
                            solver.iparm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(0)),
                            b32.ctypes.data_as(f32), x.ctypes.data_as(f32), ctypes.byref(error))
        if error.value != 0:
            raise self._error(error.value)
        return np.ascontiguousarray(x, dtype=np.float64)

    def factorize(self, K_upper: sp.csr_matrix, pattern_id, indefinite=False) -> Factorization:
        mtype = -2 if indefinite else 2
        solver = self._solver(K_upper, pattern_id, mtype)
        solver._check_A(K_upper)
        key = (pattern_id, mtype)
        data = np.ascontiguousarray(K_upper.data, dtype=np.float32) if self.precision == "single" else None
        f = Factorization()
        try:
            self._call(solver, key, 22, K_upper, np.zeros((K_upper.shape[0], 1)), data)
        except self._error as exc:
            # PARDISO's handle is unusable after an error: release its memory (else every failed
            # Cholesky leaks a factorisation) and analyse afresh next time
            del self._solvers[(pattern_id, mtype)]
            try:
                solver.free_memory(everything=True)
            except self._error:
                pass
            if mtype == 2 and "-4" in str(exc):
                f.negative_eigenvalues = -1
                f.solve = None
                return f
            raise SolverDivergedError(f"PARDISO factorisation failed: {exc}") from exc
        f.negative_eigenvalues = int(solver.get_iparm(23)) if mtype == -2 else 0

        def solve(b, solver=solver, K=K_upper):
            return self._call(solver, key, 33, K, np.asfortranarray(b, dtype=np.float64), data)

        f.solve = solve
        return f
