"""Assembly of the global stiffness matrix in a fixed sparsity pattern.

The pattern (upper triangle, CSR over all ``3 n`` dofs) holds every element's (3k)×(3k) block
(k nodes per element: 12×12 for linear tets, 30×30 for quadratic ones)
plus the dense blocks of the components (cables, ...). It is built once. Each assembly
gathers the element Hessians into the CSR values with a Taichi kernel that sums each entry's
contributions in a fixed order (bit-reproducible). Fixing vertices removes rows and columns;
the reduced pattern of each fixed set is cached, so switching between a few fixed sets (the
inchworm's front and rear legs) never rebuilds anything.
"""
import numpy as np
import scipy.sparse as sp
import taichi as ti

import tiruntime

from ..terms.pattern import element_entries, merge_entries


@ti.kernel
def _gather(data: ti.types.ndarray(), src: ti.types.ndarray(), ptr: ti.types.ndarray(),
            values: ti.types.ndarray()):
    for s in range(data.shape[0]):
        acc = 0.0
        for p in range(ptr[s], ptr[s + 1]):
            acc += values[src[p]]
        data[s] = acc


@ti.kernel
def _gather2(data: ti.types.ndarray(), src: ti.types.ndarray(), ptr: ti.types.ndarray(),
             first: ti.types.ndarray(), second: ti.types.ndarray(), scale: ti.f64):
    # two element sources in one pass: each sum in the fixed order of _gather, then first + scale·second
    for s in range(data.shape[0]):
        a = 0.0
        b = 0.0
        for p in range(ptr[s], ptr[s + 1]):
            a += first[src[p]]
            b += second[src[p]]
        data[s] = a + scale * b


def _device_array(values: np.ndarray):
    """Int32 ``values`` where the gather kernels read them: on the CPU the NumPy array itself (Taichi
    reads it in place; copying 8 M indices into a Taichi ndarray took 0.15 s at 100k tets), on a
    GPU a Taichi ndarray (copied once, not at every launch)."""
    if tiruntime.settings()["arch"] == "cpu":
        return np.ascontiguousarray(values)
    array = ti.ndarray(ti.i32, shape=values.shape)
    array.from_numpy(values)
    return array


class ReducedPattern:
    """The free-dof sub-matrix of the global pattern for one set of fixed dofs."""

    def __init__(self, rows, cols, free_mask, owner):
        keep = free_mask[rows] & free_mask[cols]
        self.keep = np.flatnonzero(keep)
        self.free = np.flatnonzero(free_mask)
        remap = -np.ones(len(free_mask), dtype=np.int64)
        remap[self.free] = np.arange(len(self.free))
        r, c = remap[rows[keep]], remap[cols[keep]]
        n = len(self.free)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=n))]).astype(np.int32)
        self.indices = c.astype(np.int32)
        self.shape = (n, n)
        self.id = (owner, free_mask.tobytes())  # identifies the sparsity pattern for symbolic reuse

    def matrix(self, full_data) -> sp.csr_matrix:
        """Upper-triangular CSR matrix of the free dofs."""
        m = sp.csr_matrix((full_data[self.keep], self.indices, self.indptr), shape=self.shape)
        m.has_sorted_indices = True
        return m


class StiffnessAssembler:
    """Global stiffness pattern of a body and its components.

    Parameters
    ----------
    body : SoftBody
    extra_dof_blocks : list of int arrays
        Dofs of the dense Hessian blocks of components.
    structures : list of (k, k) bool arrays or None
        Which entries of each block can be non-zero (None: all).
    patterns : list of :class:`~softsim.terms.pattern.Pattern`
        Further entries (the sparsity patterns of terms); :meth:`slots` maps them to values.
    """

    def __init__(self, body, extra_dof_blocks=(), structures=None, patterns=()):
        self.body = body
        ndof = body.n_dofs
        # the element blocks' entries, and the elem_hess entries (e k² + a k + b) summed into each
        keys, counts, sources = element_entries(body.mesh.tets, ndof)
        self.blocks = [np.asarray(b, dtype=np.int64) for b in extra_dof_blocks]
        structures = list(structures) if structures is not None else [None] * len(self.blocks)
        masks = [np.ones((len(d), len(d)), bool) if st is None else np.asarray(st, bool)
                 for d, st in zip(self.blocks, structures)]
        block_keys = []
        for dofs, mask in zip(self.blocks, masks):
            br, bc = np.meshgrid(dofs, dofs, indexing="ij")
            u = (br <= bc) & mask
            block_keys.append(br[u] * ndof + bc[u])
        block_keys += [p.rows * ndof + p.cols for p in patterns]   # terms' patterns (softsim.terms.pattern)
        all_keys, where = merge_entries(keys, np.concatenate(block_keys) if block_keys else np.zeros(0, np.int64))
        self._keys = all_keys
        self.rows = all_keys // ndof
        self.cols = all_keys % ndof
        self.nnz = len(all_keys)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(self.rows, minlength=ndof))])
        slot_counts = np.zeros(self.nnz, np.int64)   # entries of the components only: no element entry
        slot_counts[where] = counts
        self._src = _device_array(sources.astype(np.int32, copy=False))
        self._ptr = _device_array(np.concatenate([[0], np.cumsum(slot_counts)]).astype(np.int32))
        self._data = ti.ndarray(ti.f64 if body.dtype == np.float64 else ti.f32, shape=self.nnz)
        # Slots of each component block's upper entries, and which block entries they are.
        self._block_slots = []
        for dofs, mask in zip(self.blocks, masks):
            br, bc = np.meshgrid(np.arange(len(dofs)), np.arange(len(dofs)), indexing="ij")
            u = (dofs[br] <= dofs[bc]) & mask
            slots = np.searchsorted(all_keys, dofs[br[u]] * ndof + dofs[bc[u]])
            self._block_slots.append((slots, br[u], bc[u]))
        self._reduced = {}
        self.diagonal_slots = np.flatnonzero(self.rows == self.cols)

    def element_data(self, element_hessians=None, source=None) -> np.ndarray:
        """CSR values of the elastic stiffness (upper triangle), from the body's ``elem_hess``
        field (already computed), from an explicit (m, 3k, 3k) array (written into
        ``elem_hess``), or from ``source``, a Taichi ndarray laid out as ``elem_hess`` (which then
        stays untouched)."""
        if element_hessians is not None:
            self.body.elem_hess.from_numpy(np.ascontiguousarray(element_hessians, dtype=self.body.dtype).ravel())
        if self.body.dtype == np.float64:   # the kernel writes the float64 values straight into the result
            out = np.empty(self.nnz)
            _gather(out, self._src, self._ptr, self.body.elem_hess if source is None else source)
            return out
        _gather(self._data, self._src, self._ptr, self.body.elem_hess if source is None else source)
        return self._data.to_numpy().astype(np.float64)

    def element_data_sum(self, first, second, scale=1.0) -> np.ndarray:
        """CSR values (upper triangle) of first + ``scale`` × second, two sources of per-element
        blocks (Taichi ndarrays laid out as ``elem_hess``, or None for ``elem_hess`` itself), in one
        pass over the pattern: each sum in the fixed order of :meth:`element_data`, the same values
        as ``element_data(first) + scale * element_data(second)`` up to the rounding of that
        final multiply-add."""
        body = self.body
        first = body.elem_hess if first is None else first
        second = body.elem_hess if second is None else second
        if body.dtype != np.float64:
            return self.element_data(source=first) + float(scale) * self.element_data(source=second)
        out = np.empty(self.nnz)
        _gather2(out, self._src, self._ptr, first, second, float(scale))
        return out

    def gather(self, source) -> np.ndarray:
        """CSR values (upper triangle) of per-element (3k)×(3k) blocks in ``source``, a Taichi ndarray
        laid out as the body's ``elem_hess`` (left untouched), summed in the fixed order."""
        return self.element_data(source=source)

    def slots(self, pattern) -> np.ndarray:
        """Positions in the CSR values of the entries of ``pattern`` (a
        :class:`~softsim.terms.pattern.Pattern` this assembler was built with)."""
        ndof = self.body.n_dofs
        keys = pattern.rows * ndof + pattern.cols
        slots = np.searchsorted(self._keys, keys)
        if len(keys) and (slots.max() >= self.nnz or np.any(self._keys[slots] != keys)):
            raise ValueError("pattern has entries outside the stiffness pattern")
        return slots

    def add_block(self, data, block_index, H):
        """Add a component's dense block ``H`` (in the order of its dofs) into ``data``."""
        slots, i, j = self._block_slots[block_index]
        data[slots] += H[i, j]

    def reduced(self, free_mask) -> ReducedPattern:
        key = free_mask.tobytes()
        if key not in self._reduced:
            self._reduced[key] = ReducedPattern(self.rows, self.cols, free_mask, owner=id(self))
        return self._reduced[key]

    def full_matrix(self, data) -> sp.csr_matrix:
        """The symmetric matrix over all dofs (for tests and diagnostics)."""
        n = self.body.n_dofs
        U = sp.csr_matrix((data, (self.rows, self.cols)), shape=(n, n))
        return (U + sp.triu(U, 1).T).tocsr()
