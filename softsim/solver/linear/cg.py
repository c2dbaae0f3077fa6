"""Preconditioned conjugate gradients in Taichi kernels (no factorisation).

:class:`CGSolver` has the interface of the direct solvers (``factorize(K_upper, pattern_id)``
returning a :class:`~softsim.solver.linear.base.Factorization`), but "factorising" only copies the
matrix values into persistent Taichi ndarrays and builds the (block-)Jacobi preconditioner; each
``solve`` runs preconditioned CG with three compiled kernels per iteration (sparse
matrix-vector product fused with pᵀAp, the x/r/z update fused with rᵀz and rᵀr, the direction
update). The kernels are compiled once per dtype and the ndarrays are allocated once per sparsity
pattern, so nothing is rebuilt per call (unlike ``ti.linalg.MatrixFreeCG``).

The product uses the assembled symmetric matrix (the full CSR is gathered from the upper
triangle by a cached permutation) rather than re-applying the 12×12 element Hessians: the matrix
holds all Hessian terms (inertia, cables, SPD projection) and per vertex needs ~4× less memory
traffic than the element blocks. Dot products are summed per fixed chunk and then in a fixed
order, so results do not depend on the number of threads.

CG needs a positive-definite matrix. It cannot report the inertia up front
(``negative_eigenvalues`` is None); if it meets a direction of non-positive curvature it stops
there and returns the current iterate (or the preconditioned residual on the first iteration), a
descent direction for Newton's line search, and sets ``negative_curvature``.
"""
import numpy as np
import scipy.sparse as sp
import taichi as ti

from ...errors import SolverDivergedError
from .base import Factorization

_CHUNK = 3 * 256  # rows per partial sum (a multiple of 3 so 3×3 blocks never straddle chunks)
_arr = ti.types.ndarray()


@ti.kernel
def _spmv_dot(indptr: _arr, indices: _arr, data: _arr, p: _arr, y: _arr, partial: _arr) -> ti.f64:
    """y = A p and return pᵀ y."""
    n = p.shape[0]
    for c in range(partial.shape[0]):
        s = 0.0
        for i in range(c * _CHUNK, ti.min((c + 1) * _CHUNK, n)):
            acc = 0.0
            for k in range(indptr[i], indptr[i + 1]):
                acc += data[k] * p[indices[k]]
            y[i] = acc
            s += acc * p[i]
        partial[c] = s
    total = 0.0
    ti.loop_config(serialize=True)
    for c in range(partial.shape[0]):
        total += partial[c]
    return total


@ti.kernel
def _update_precondition(alpha: ti.f64, x: _arr, r: _arr, p: _arr, y: _arr, z: _arr, pinv: _arr,
                         block: ti.i32, partial: _arr, partial2: _arr) -> ti.types.vector(2, ti.f64):
    """x += α p, r −= α y, z = P⁻¹ r; return (rᵀz, rᵀr). ``pinv`` is (n/3, 3, 3) for block Jacobi
    (``block`` = 1) or (n,) inverse diagonal."""
    n = x.shape[0]
    for c in range(partial.shape[0]):
        s = 0.0
        s2 = 0.0
        for i in range(c * _CHUNK, ti.min((c + 1) * _CHUNK, n)):
            x[i] += alpha * p[i]
            r[i] -= alpha * y[i]
        lo = c * _CHUNK
        hi = ti.min((c + 1) * _CHUNK, n)
        if block == 1:
            for v in range(lo // 3, hi // 3):
                for a in ti.static(range(3)):
                    acc = 0.0
                    for b in ti.static(range(3)):
                        acc += pinv[v * 9 + a * 3 + b] * r[3 * v + b]
                    z[3 * v + a] = acc
        else:
            for i in range(lo, hi):
                z[i] = pinv[i] * r[i]
        for i in range(lo, hi):
            s += r[i] * z[i]
            s2 += r[i] * r[i]
        partial[c] = s
        partial2[c] = s2
    t1 = 0.0
    t2 = 0.0
    ti.loop_config(serialize=True)
    for c in range(partial.shape[0]):
        t1 += partial[c]
        t2 += partial2[c]
    return ti.Vector([t1, t2])


@ti.kernel
def _direction(beta: ti.f64, z: _arr, p: _arr):
    """p = z + β p."""
    for i in range(p.shape[0]):
        p[i] = z[i] + beta * p[i]


class _Workspace:
    """Persistent arrays of one sparsity pattern: full-CSR structure and CG vectors."""

    def __init__(self, K_upper: sp.csr_matrix, dtype):
        n = K_upper.shape[0]
        Ku = K_upper.tocoo()
        k = np.arange(Ku.nnz)
        strict = Ku.row != Ku.col
        rows = np.concatenate([Ku.row, Ku.col[strict]])
        cols = np.concatenate([Ku.col, Ku.row[strict]])
        src = np.concatenate([k, k[strict]])
        order = np.lexsort((cols, rows))
        self.src = src[order]
        self.n, self.nnz = n, len(order)
        self.upper_nnz = Ku.nnz
        indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))])
        fp = ti.f64 if dtype == np.float64 else ti.f32
        self.dtype = dtype
        self.indptr = ti.ndarray(ti.i32, shape=n + 1)
        self.indices = ti.ndarray(ti.i32, shape=self.nnz)
        self.data = ti.ndarray(fp, shape=self.nnz)
        self.indptr.from_numpy(indptr.astype(np.int32))
        self.indices.from_numpy(cols[order].astype(np.int32))
        sorted_rows = rows[order]
        self.diag_pos = np.flatnonzero(sorted_rows == cols[order])
        self.diag_rows = sorted_rows[self.diag_pos]
        # 3×3 diagonal blocks (rows and columns in the same consecutive triple)
        rr, cc = sorted_rows, cols[order]
        self.block_pos = np.flatnonzero(rr // 3 == cc // 3)
        self.block_flat = (rr[self.block_pos] // 3) * 9 + (rr[self.block_pos] % 3) * 3 + cc[self.block_pos] % 3
        nchunks = max(1, -(-n // _CHUNK))
        self.partial = ti.ndarray(ti.f64, shape=nchunks)
        self.partial2 = ti.ndarray(ti.f64, shape=nchunks)
        self.x, self.r, self.p, self.y, self.z = (ti.ndarray(fp, shape=n) for _ in range(5))
        self.pinv_diag = ti.ndarray(fp, shape=n)
        self.pinv_block = ti.ndarray(fp, shape=max(1, 3 * n))


class CGFactorization(Factorization):
    """Values of one matrix loaded into the workspace; ``solve`` runs PCG."""

    negative_eigenvalues = None

    def __init__(self, solver, ws, block):
        self._solver, self._ws, self._block = solver, ws, block
        self.iterations = []  # CG iterations of each solved right-hand side
        self.negative_curvature = False

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        if b.ndim == 2:
            return np.column_stack([self._solve1(b[:, j]) for j in range(b.shape[1])]) if b.shape[1] else \
                np.zeros((b.shape[0], 0))
        return self._solve1(b)

    def _solve1(self, b):
        ws, s = self._ws, self._solver
        if b.shape != (ws.n,):
            raise ValueError(f"right-hand side has shape {b.shape}, expected ({ws.n},)")
        if not np.all(np.isfinite(b)):
            raise SolverDivergedError("CG: right-hand side is not finite")
        bnorm = float(np.linalg.norm(b))
        if bnorm == 0.0:
            self.iterations.append(0)
            return np.zeros(ws.n)
        pinv = ws.pinv_block if self._block else ws.pinv_diag
        ws.x.fill(0.0)
        ws.r.from_numpy(b.astype(ws.dtype))
        ws.p.fill(0.0)
        ws.y.fill(0.0)
        # z = P⁻¹ r (α = 0 leaves x and r unchanged)
        rz, rr = _update_precondition(0.0, ws.x, ws.r, ws.p, ws.y, ws.z, pinv, int(self._block),
                                      ws.partial, ws.partial2)
        ws.p.copy_from(ws.z)
        target = (s.tolerance * bnorm) ** 2
        it = 0
        while rr > target:
            if it >= s.max_iterations:
                raise SolverDivergedError(
                    f"CG did not reach relative residual {s.tolerance:.1e} in {s.max_iterations} iterations "
                    f"(reached {np.sqrt(rr) / bnorm:.2e})", [float(np.sqrt(rr) / bnorm)])
            pAp = _spmv_dot(ws.indptr, ws.indices, ws.data, ws.p, ws.y, ws.partial)
            if not pAp > 0.0:
                self.negative_curvature = True
                if it == 0:
                    self.iterations.append(0)
                    return ws.z.to_numpy().astype(np.float64)
                break
            alpha = rz / pAp
            rz_new, rr = _update_precondition(alpha, ws.x, ws.r, ws.p, ws.y, ws.z, pinv, int(self._block),
                                              ws.partial, ws.partial2)
            _direction(rz_new / rz, ws.z, ws.p)
            rz = rz_new
            it += 1
        self.iterations.append(it)
        s.total_iterations += it
        return ws.x.to_numpy().astype(np.float64)


class CGSolver:
    """Jacobi / block-Jacobi preconditioned CG in Taichi kernels.

    Parameters
    ----------
    tolerance : float
        Relative residual ‖b − K x‖ / ‖b‖ at which a solve stops.
    max_iterations : int
        CG iterations before :class:`~softsim.errors.SolverDivergedError`.
    preconditioner : {"block_jacobi", "jacobi"}
        ``block_jacobi`` inverts each vertex's 3×3 diagonal block (it assumes the free dofs come
        in consecutive x, y, z triples, true when whole vertices are fixed, and falls back to
        ``jacobi`` when the size is not a multiple of 3 or a block is singular).
    """

    name = "cg"

    @staticmethod
    def is_available() -> bool:
        return True

    def __init__(self, tolerance=1e-6, max_iterations=20000, preconditioner="block_jacobi"):
        if preconditioner not in ("block_jacobi", "jacobi"):
            raise ValueError(f"preconditioner must be 'block_jacobi' or 'jacobi', got {preconditioner!r}")
        if not 0 < tolerance < 1:
            raise ValueError(f"CG tolerance must lie in (0, 1), got {tolerance}")
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.preconditioner = preconditioner
        self._workspaces = {}
        self.total_iterations = 0

    def factorize(self, K_upper: sp.csr_matrix, pattern_id=None, indefinite=False) -> CGFactorization:
        """Load K into the workspace of ``pattern_id`` and build the preconditioner.

        ``indefinite`` is accepted for interface compatibility; CG still assumes K positive definite
        and stops at the first direction of non-positive curvature (see the module docstring).
        """
        from ...backend import ensure_initialized, settings
        ensure_initialized()
        dtype = np.float64 if settings()["precision"] == "float64" else np.float32
        ws = self._workspaces.get(pattern_id)
        if ws is None or ws.upper_nnz != K_upper.nnz or ws.n != K_upper.shape[0]:
            ws = _Workspace(K_upper, dtype)
            self._workspaces[pattern_id] = ws
        values = np.asarray(K_upper.data, dtype=np.float64)
        if not np.all(np.isfinite(values)):
            raise SolverDivergedError("CG: matrix has non-finite entries")
        full = values[ws.src]
        ws.data.from_numpy(full.astype(dtype))
        diag = np.zeros(ws.n)
        diag[ws.diag_rows] = full[ws.diag_pos]
        if np.any(diag <= 0):
            i = int(np.argmin(diag))
            f = CGFactorization(self, ws, False)
            f.negative_eigenvalues = 1  # a non-positive diagonal entry: K is not positive definite
            ws.pinv_diag.from_numpy(np.where(diag > 0, 1.0 / np.where(diag > 0, diag, 1.0),
                                             1.0 / max(abs(diag[i]), 1e-300)).astype(dtype))
            return f
        ws.pinv_diag.from_numpy((1.0 / diag).astype(dtype))
        block = self.preconditioner == "block_jacobi" and ws.n % 3 == 0
        if block:
            blocks = np.zeros(3 * ws.n)
            blocks[ws.block_flat] = full[ws.block_pos]
            blocks = blocks.reshape(-1, 3, 3)
            try:
                inv = np.linalg.inv(blocks)
            except np.linalg.LinAlgError:
                block = False
            else:
                if not np.all(np.isfinite(inv)):
                    block = False
                else:
                    ws.pinv_block.from_numpy(inv.reshape(-1).astype(dtype))
        return CGFactorization(self, ws, block)
