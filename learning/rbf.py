"""Gaussian RBF network with centres on a regular lattice (paper section II).

Unit i has activation ``s_i(Z) = exp(-||Z - mu_i||^2 / eta^2)``. The default lattice is the
paper's ``[-1.2:0.15:1.2]^3`` (17^3 = 4913 nodes) with width eta = 0.15 (the spacing). Nodes are
numbered in C order over the lattice axes: node (i0, i1, i2) has index ``(i0*n1 + i1)*n2 + i2``.

Sparse evaluation computes only the units within ``cutoff * eta`` of Z (at 4 eta the activation is
exp(-16) ~ 1.1e-7, below every other error in the method); dense evaluation is the reference.

Size limits: the node count grows as (points per axis)^q, so a lattice over many inputs quickly
needs more memory than any machine has (17 points over 9 inputs: 1.2e11 nodes, 880 GiB per weight
column). A lattice of more than :data:`MAX_NODES` nodes, and a sparse evaluation whose
neighbourhood scan (at most ``min(2 reach + 1, points)`` candidates per axis, so never more than
the node count) would need more than :data:`MAX_STENCIL_BYTES` for a single input row, raise
:class:`~learning.errors.LatticeSizeError` before anything is allocated.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import LatticeSizeError

#: Rows of Z evaluated at once in :meth:`RBFLattice.sparse_activations` (bounds temporary memory).
CHUNK_ROWS = 2048

#: Default limit on the node count of an :class:`RBFLattice` (override per lattice with
#: ``max_nodes=``, or change this constant). 4e6 nodes: 31 MiB per float64 weight column.
MAX_NODES = 4_000_000

#: Limit on the temporary memory (bytes) of one chunk of the sparse evaluation; chunks shrink
#: to fit it, and a neighbourhood that does not fit even for one row is an error.
MAX_STENCIL_BYTES = 256 * 2 ** 20

#: Temporary bytes per (input row, candidate neighbour) in the sparse evaluation (distances,
#: indices and masks, with their gathered copies).
_STENCIL_ENTRY_BYTES = 34


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024


class RBFLattice:
    """Gaussian units on a regular lattice in any input dimension.

    Parameters
    ----------
    low, high : float or array-like, shape (q,)
        First and last centre along each axis (normalised units).
    spacing : float or array-like, shape (q,)
        Lattice step along each axis.
    width : float, optional
        Gaussian width eta (default: the smallest spacing).
    dim : int
        Input dimension q when low, high and spacing are all scalars (ignored otherwise).
    max_nodes : int, optional
        Largest accepted node count (default :data:`MAX_NODES`, read at construction).

    Raises
    ------
    LatticeSizeError
        More than ``max_nodes`` nodes (the message gives the count and the memory per weight
        column).
    """

    def __init__(self, low=-1.2, high=1.2, spacing=0.15, width=None, dim=3, max_nodes=None):
        sizes = {np.size(v) for v in (low, high, spacing)} - {1}
        if len(sizes) > 1:
            raise ValueError(f"low, high and spacing have different lengths {sorted(sizes)}")
        q = sizes.pop() if sizes else int(dim)
        self.low = np.broadcast_to(np.asarray(low, dtype=float), (q,)).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=float), (q,)).copy()
        self.spacing = np.broadcast_to(np.asarray(spacing, dtype=float), (q,)).copy()
        if np.any(self.spacing <= 0):
            raise ValueError(f"lattice spacing must be positive, got {self.spacing}")
        if np.any(self.high < self.low):
            raise ValueError(f"lattice high {self.high} below low {self.low}")
        counts = (self.high - self.low) / self.spacing
        self.shape = tuple(int(c) for c in np.round(counts).astype(int) + 1)
        if not np.allclose(np.round(counts), counts, atol=1e-9):
            raise ValueError(f"(high - low) / spacing must be whole numbers, got {counts}")
        limit = MAX_NODES if max_nodes is None else int(max_nodes)
        n_nodes = math.prod(self.shape)
        if n_nodes > limit:
            axes = " x ".join(str(m) for m in self.shape)
            raise LatticeSizeError(
                f"RBF lattice of {axes} = {n_nodes:,} nodes over {q} inputs exceeds the limit of "
                f"{limit:,} nodes: it would need {_bytes(8.0 * n_nodes)} per float64 weight column "
                f"(limit {_bytes(8.0 * limit)}); use a coarser spacing or fewer inputs, or raise the "
                "limit with RBFLattice(..., max_nodes=N) or learning.rbf.MAX_NODES")
        self.width = float(np.min(self.spacing) if width is None else width)
        if not self.width > 0:
            raise ValueError(f"RBF width must be positive, got {width}")
        self._strides = np.array([int(np.prod(self.shape[d + 1:])) for d in range(q)], dtype=np.int64)

    # -- geometry -----------------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Input dimension q."""
        return self.low.size

    @property
    def n_nodes(self) -> int:
        """Number of units N."""
        return int(np.prod(self.shape))

    def axis_values(self, axis: int) -> np.ndarray:
        """Centre coordinates along one axis."""
        return self.low[axis] + np.arange(self.shape[axis]) * self.spacing[axis]

    @property
    def centres(self) -> np.ndarray:
        """All centres, shape (N, q), in node order."""
        grids = np.meshgrid(*[self.axis_values(d) for d in range(self.dim)], indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)

    def node_index(self, multi_index) -> np.ndarray:
        """Flat node index of lattice multi-indices (..., q)."""
        return np.asarray(multi_index, dtype=np.int64) @ self._strides

    def slice_nodes(self, axis: int = 2, value: float = 0.0) -> np.ndarray:
        """Indices of the nodes on the lattice plane ``axis`` nearest to ``value`` (in node order)."""
        i = int(np.argmin(np.abs(self.axis_values(axis) - value)))
        grid = np.arange(self.n_nodes).reshape(self.shape)
        return np.take(grid, i, axis=axis).ravel()

    # -- evaluation ---------------------------------------------------------------------------
    def _check_Z(self, Z) -> np.ndarray:
        Z = np.asarray(Z, dtype=float)
        if Z.ndim == 1:
            Z = Z.reshape(1, -1)
        if Z.ndim != 2 or Z.shape[1] != self.dim:
            raise ValueError(f"Z must have shape (n, {self.dim}), got {np.shape(Z)}")
        if not np.all(np.isfinite(Z)):
            raise ValueError("Z contains non-finite values")
        return Z

    def activations(self, Z) -> np.ndarray:
        """Dense S(Z), shape (n, N): the reference evaluation."""
        Z = self._check_Z(Z)
        C = self.centres
        d2 = np.zeros((Z.shape[0], C.shape[0]))
        for d in range(self.dim):
            d2 += (Z[:, d, None] - C[None, :, d]) ** 2
        return np.exp(-d2 / self.width ** 2)

    def sparse_activations(self, Z, cutoff: float = 4.0):
        """Sparse S(Z): only units with ``||Z - mu_i|| <= cutoff * eta``.

        Parameters
        ----------
        Z : array-like, shape (n, q)
        cutoff : float
            Radius in units of the width eta.

        Returns
        -------
        indices : ndarray of int64, shape (n, M)
            Node indices of each row's units (ascending); rows shorter than M are padded with -1.
        values : ndarray of float64, shape (n, M)
            Their activations; padding is 0.0.
        """
        indptr, indices, values = self.sparse_csr(Z, cutoff)
        n = indptr.size - 1
        counts = np.diff(indptr)
        M = max(int(counts.max()) if n else 0, 1)
        rows = np.repeat(np.arange(n), counts)
        pos = np.arange(indices.size) - indptr[rows]
        idx = np.full((n, M), -1, dtype=np.int64)
        val = np.zeros((n, M))
        idx[rows, pos] = indices
        val[rows, pos] = values
        return idx, val

    def sparse_csr(self, Z, cutoff: float = 4.0):
        """Sparse S(Z) in compressed-row form.

        Returns
        -------
        indptr : ndarray of int64, shape (n+1,)
            Row r's units are ``indices[indptr[r]:indptr[r+1]]`` (ascending node order).
        indices : ndarray of int32, shape (nnz,)
        values : ndarray of float64, shape (nnz,)
        """
        Z = self._check_Z(Z)
        if not cutoff > 0:
            raise ValueError(f"cutoff must be positive, got {cutoff}")
        radius = float(cutoff) * self.width
        # the nearest lattice index is within half a spacing, so |offset| <= radius/h + 1/2
        reach = np.floor(radius / self.spacing + 0.5 + 1e-9).astype(int)
        rows = self._chunk_rows(reach, cutoff)
        parts = [self._sparse_chunk(Z[s:s + rows], radius, reach)
                 for s in range(0, Z.shape[0], rows)]
        counts = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, np.int64)
        indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        indices = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0, np.int32)
        values = np.concatenate([p[2] for p in parts]) if parts else np.zeros(0)
        return indptr, indices, values

    def _chunk_rows(self, reach, cutoff) -> int:
        """Rows per chunk so that the neighbourhood scan stays within :data:`MAX_STENCIL_BYTES`."""
        window = self._window(reach)
        stencil = math.prod(window)
        per_row = stencil * _STENCIL_ENTRY_BYTES
        if per_row > MAX_STENCIL_BYTES:
            sides = " x ".join(str(m) for m in window)
            raise LatticeSizeError(
                f"sparse RBF evaluation over {self.dim} inputs scans {sides} = {stencil:,} candidate "
                f"nodes per input row (cutoff {cutoff} x width {self.width} / spacing), "
                f"{_bytes(per_row)} per row, above the limit of {_bytes(MAX_STENCIL_BYTES)}; use fewer "
                "inputs, a smaller cutoff or width, or raise learning.rbf.MAX_STENCIL_BYTES")
        return max(1, min(CHUNK_ROWS, MAX_STENCIL_BYTES // per_row))

    def _window(self, reach):
        """Candidate lattice indices per axis: ``min(2 reach + 1, points on the axis)``."""
        return tuple(min(int(2 * r + 1), m) for r, m in zip(reach, self.shape))

    def _sparse_chunk(self, Z, radius, reach):
        # Per axis, the units within the radius have indices within ``reach`` of the nearest
        # lattice index; scan a window of that width moved inside the lattice (so a coarse axis
        # costs only its own points), then keep the candidates within the radius.
        n, q = Z.shape
        window = self._window(reach)
        full = (n,) + window
        d2 = np.zeros((n,) + (1,) * q)
        flat = np.zeros((n,) + (1,) * q, dtype=np.int64)
        for d in range(q):
            # clip far-away points (no unit is in range of them either way): no overflow below
            margin = (reach[d] + 1) * self.spacing[d]
            z = np.clip(Z[:, d], self.low[d] - margin, self.high[d] + margin)
            near = np.round((z - self.low[d]) / self.spacing[d]).astype(np.int64)
            start = np.clip(near - reach[d], 0, self.shape[d] - window[d])
            i_d = start[:, None] + np.arange(window[d])[None, :]     # (n, m_d), all on the lattice
            mu = self.low[d] + i_d * self.spacing[d]
            shape = [n] + [1] * q
            shape[d + 1] = window[d]
            d2 = d2 + ((z[:, None] - mu) ** 2).reshape(shape)
            flat = flat + (i_d * self._strides[d]).reshape(shape)
        mask = (d2 <= radius * radius).reshape(n, -1)
        rows, cols = np.nonzero(mask)
        d2 = np.broadcast_to(d2, full).reshape(n, -1)[rows, cols]
        flat = np.broadcast_to(flat, full).reshape(n, -1)[rows, cols]
        counts = np.bincount(rows, minlength=n)
        return counts, flat.astype(np.int32), np.exp(-d2 / self.width ** 2)

    def evaluate(self, W, Z, cutoff: float = 4.0) -> np.ndarray:
        """Network output ``W^T S(Z)`` (sparse), W shape (N,) or (N, p); result (n,) or (n, p)."""
        W = np.asarray(W, dtype=float)
        if W.shape[0] != self.n_nodes:
            raise ValueError(f"weights have {W.shape[0]} rows, lattice has {self.n_nodes} nodes")
        idx, val = self.sparse_activations(Z, cutoff)
        safe = np.where(idx >= 0, idx, 0)
        if W.ndim == 1:
            return np.einsum("nm,nm->n", val, W[safe])
        return np.einsum("nm,nmp->np", val, W[safe])

    # -- storage ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"low": self.low.tolist(), "high": self.high.tolist(),
                "spacing": self.spacing.tolist(), "width": self.width}

    @classmethod
    def from_dict(cls, d: dict) -> "RBFLattice":
        return cls(d["low"], d["high"], d["spacing"], d["width"], dim=len(d["low"]))

    def __eq__(self, other):
        return isinstance(other, RBFLattice) and self.to_dict() == other.to_dict()

    def __repr__(self):
        return f"RBFLattice(shape={self.shape}, n_nodes={self.n_nodes}, width={self.width})"

