"""Sparsity patterns of a term's Hessian, and the forms its values take.

Every pattern lists the upper-triangle entries (``rows <= cols``, global dofs ``3 v + axis``) the
Hessian may fill, as ``rows`` / ``cols`` (the assembler builds the stiffness pattern from them and
the contract test checks that every non-zero lies in them). :meth:`Pattern.take` turns the
values :meth:`~softsim.terms.base.Term.hessian` returns into one value per listed entry.

:func:`element_entries` builds the entries of a mesh's element blocks (and, for the assembler,
where each element block entry goes) without sorting the (3k)² entries of every element: it
groups the k² node pairs of the elements once and expands each pair into its 3×3 dof block
arithmetically (0.1-0.2 s at 100k linear tets instead of 2 s); :func:`merge_entries` adds
further entries (cables, contact) to them.
"""
import numpy as np


def element_entries(tets, n_dofs):
    """The upper-triangle dof entries of the element blocks of ``tets`` and, for each, the
    element block entries that add up to it.

    The entries are those of every element's (3k)×(3k) block (k = ``tets.shape[1]`` nodes,
    local dof ``3 a + axis``) with ``row <= col``, global dof ``3 v + axis``.

    Parameters
    ----------
    tets : (m, k) int array
        Node indices of the elements.
    n_dofs : int
        Number of global dofs (at least 3 × the largest node index + 3).

    Returns
    -------
    keys : (nnz,) int64 array
        ``row * n_dofs + col`` of the entries, ascending (so in CSR order).
    counts : (nnz,) int64 array
        How many element block entries add up to each entry.
    sources : int32 array (int64 where the indices do not fit)
        The element block entries, as flat indices ``e (3k)² + p (3k) + q`` of local entry
        (p, q) of element e, grouped by entry in the order of ``keys`` and, within an entry, by
        ascending element: entry s sums ``sources[ptr[s]:ptr[s + 1]]`` with ``ptr`` the running
        sum of ``counts`` (the fixed summation order of the assembler's gather).
    """
    tets = np.ascontiguousarray(tets, dtype=np.int64)
    n_dofs = int(n_dofs)
    m, nodes = tets.shape
    k = 3 * nodes
    if m == 0:
        empty = np.zeros(0, np.int64)
        return empty, empty, empty
    if nodes > 1 and np.any(np.diff(np.sort(tets, axis=1), axis=1) == 0):
        return _element_entries_by_sorting(tets, n_dofs)   # an element repeats a node
    # 1. node pairs (a, b) of every element with v_a < v_b, or a == b: the node blocks whose dof
    #    entries lie in the upper triangle (all 9 of them if v_a < v_b, 6 on a diagonal block)
    a, b = np.triu_indices(nodes)
    va, vb = tets[:, a], tets[:, b]                        # (m, pairs), element-major
    swap = va > vb                                         # (a, b) with v_a > v_b: use (b, a)
    la = np.where(swap, b, a)                              # local nodes of the upper pair
    lb = np.where(swap, a, b)
    lo, hi = np.minimum(va, vb).ravel(), np.maximum(va, vb).ravel()
    n_nodes = int(tets.max()) + 1
    node_key = lo * n_nodes + hi
    order = np.argsort(node_key, kind="stable")            # by node pair, then by element
    sorted_key = node_key[order]
    first = np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])
    pair_count = np.diff(np.r_[first, len(sorted_key)])     # elements sharing each node pair
    pair_lo, pair_hi = lo[order[first]], hi[order[first]]
    # 2. dof entries in CSR order: node row v gives dof rows 3v + i; in row 3v + i the pairs of
    #    node row v in ascending v_b, each with columns 3 v_b + j (j >= i on the diagonal block)
    pairs_per_node = np.bincount(pair_lo, minlength=n_nodes)
    node_start = np.r_[0, np.cumsum(pairs_per_node)][:-1]
    rank = np.arange(len(pair_lo)) - node_start[pair_lo]    # 0 for the diagonal pair (first in its row)
    diagonal = pair_lo == pair_hi
    if np.any(diagonal != (rank == 0)):                     # cannot happen for elements without repeated nodes
        raise AssertionError("element_entries: node row without its diagonal block")
    i, j = np.divmod(np.arange(9), 3)
    keep = ~diagonal[:, None] | (j >= i)[None, :]           # (pairs, 9)
    row_length = 3 * pairs_per_node[:, None] - np.arange(3)[None, :]       # dof row 3v + i: 3 L_v - i entries
    row_length[pairs_per_node == 0] = 0
    row_start = np.r_[0, np.cumsum(row_length.ravel())][:-1].reshape(n_nodes, 3)
    position = np.where(diagonal[:, None], j - i, (3 - i) + 3 * (rank[:, None] - 1) + j)   # within the dof row
    slot = row_start[pair_lo[:, None], i[None, :]] + position                            # (pairs, 9)
    nnz = int(row_length.sum())
    pair_of = np.empty(nnz, np.int64)
    ij_of = np.empty(nnz, np.int64)
    pair_index = np.broadcast_to(np.arange(len(pair_lo))[:, None], keep.shape)
    pair_of[slot[keep]] = pair_index[keep]
    ij_of[slot[keep]] = np.broadcast_to(np.arange(9)[None, :], keep.shape)[keep]
    ei, ej = np.divmod(ij_of, 3)
    keys = (3 * pair_lo[pair_of] + ei) * n_dofs + 3 * pair_hi[pair_of] + ej
    counts = pair_count[pair_of]
    # 3. the element block entries of every dof entry: those of its node pair (grouped by
    #    ``order``), each moved by the entry's (i, j) within the node block; in int32 where the
    #    flat indices fit (half the memory traffic of the largest arrays)
    total = int(counts.sum())
    index_type = np.int32 if max(m * k * k, total) < 2 ** 31 else np.int64
    base = ((np.arange(m) * (k * k))[:, None] + 3 * la * k + 3 * lb).ravel()[order].astype(index_type)
    pair_start = np.r_[0, np.cumsum(pair_count)][:-1]
    entry_start = np.cumsum(counts) - counts
    index = np.arange(total, dtype=index_type)
    index += np.repeat((pair_start[pair_of] - entry_start).astype(index_type), counts)
    sources = np.take(base, index)
    sources += np.repeat((ei * k + ej).astype(index_type), counts)
    return keys, counts.astype(np.int64), sources


def _element_entries_by_sorting(tets, n_dofs):
    """:func:`element_entries` by sorting all (3k)² entries of every element (any ``tets``)."""
    m, k = len(tets), 3 * tets.shape[1]
    ldof = (3 * tets[:, :, None] + np.arange(3)).reshape(m, k)
    R = np.repeat(ldof, k, axis=1).ravel()
    C = np.tile(ldof, (1, k)).ravel()
    contrib = np.flatnonzero(R <= C)
    entry = R[contrib] * n_dofs + C[contrib]
    keys, slot = np.unique(entry, return_inverse=True)
    order = np.argsort(slot, kind="stable")
    return keys, np.bincount(slot, minlength=len(keys)).astype(np.int64), contrib[order].astype(np.int64)


def merge_entries(keys, extra):
    """Add the entries ``extra`` (keys, any order, duplicates allowed) to the ascending unique
    ``keys``.

    Returns
    -------
    merged : int64 array
        The ascending union.
    where : int64 array
        Position in ``merged`` of each of ``keys``.
    """
    keys = np.asarray(keys, dtype=np.int64)
    extra = np.unique(np.asarray(extra, dtype=np.int64))
    if len(keys):
        at = np.minimum(np.searchsorted(keys, extra), len(keys) - 1)
        extra = extra[keys[at] != extra]
    if len(extra) == 0:
        return keys, np.arange(len(keys))
    at = np.searchsorted(keys, extra)
    merged = np.insert(keys, at, extra)
    where = np.arange(len(keys)) + np.cumsum(np.bincount(at, minlength=len(keys) + 1))[:len(keys)]
    return merged, where


class Pattern:
    """Generic COO pattern: ``hessian`` returns one value per entry (rows[k], cols[k]).

    Parameters
    ----------
    rows, cols : int arrays
        Global dofs of the upper-triangle entries (``rows <= cols``, no duplicates).
    """

    def __init__(self, rows, cols):
        self.rows = np.asarray(rows, dtype=np.int64).ravel()
        self.cols = np.asarray(cols, dtype=np.int64).ravel()
        if self.rows.shape != self.cols.shape:
            raise ValueError(f"pattern: {len(self.rows)} rows but {len(self.cols)} cols")
        if np.any(self.rows > self.cols):
            raise ValueError("pattern: entries must lie in the upper triangle (rows <= cols)")

    def take(self, values):
        """One value per entry, in the order of ``rows`` / ``cols``."""
        return values

    def key(self):
        """Identifies the pattern (for dynamic patterns: rebuild when it changes)."""
        return (self.rows.tobytes(), self.cols.tobytes())


class BlockPattern(Pattern):
    """A dense block on a few dofs: ``hessian`` returns the symmetric (k, k) block in the order
    of ``dofs``; ``mask`` ((k, k) bool, default all) says which entries can be non-zero."""

    def __init__(self, dofs, mask=None):
        self.dofs = np.asarray(dofs, dtype=np.int64)
        k = len(self.dofs)
        mask = np.ones((k, k), bool) if mask is None else np.asarray(mask, bool)
        i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
        upper = (self.dofs[i] <= self.dofs[j]) & mask
        self._i, self._j = i[upper], j[upper]
        super().__init__(self.dofs[self._i], self.dofs[self._j])

    def take(self, values):
        return values[self._i, self._j]


class DiagonalPattern(Pattern):
    """Diagonal entries on ``dofs``: ``hessian`` returns one value per dof."""

    def __init__(self, dofs):
        self.dofs = np.asarray(dofs, dtype=np.int64)
        super().__init__(self.dofs, self.dofs)


class ElementPattern(Pattern):
    """(3k)×(3k) blocks on the body's elements, k = ``tets.shape[1]`` nodes per element (12×12
    for linear tets, 30×30 for quadratic ones; local dof ``3 a + axis`` of node a of the
    element): ``hessian`` returns :class:`ElementBlocks` (gathered by the assembler's
    fixed-order kernel) or :class:`Assembled` values."""

    def __init__(self, tets, n_dofs):
        self.tets = np.asarray(tets)
        self.n_dofs = int(n_dofs)
        self._rows = self._cols = None

    def _entries(self):
        if self._rows is None:   # built on first use (the assembler needs only the tets)
            keys = element_entries(self.tets, self.n_dofs)[0]
            self._rows, self._cols = keys // self.n_dofs, keys % self.n_dofs
        return self._rows, self._cols

    @property
    def rows(self):
        return self._entries()[0]

    @property
    def cols(self):
        return self._entries()[1]

    def take(self, values):
        raise TypeError("element patterns are assembled by the stiffness assembler (ElementBlocks)")


class ElementBlocks:
    """Hessian values of an :class:`ElementPattern` term as per-element (3k)×(3k) blocks (12×12
    linear, 30×30 quadratic).

    Parameters
    ----------
    source : None, Taichi ndarray or (m, 3k, 3k) array
        None: the body's ``elem_hess`` buffer (already computed); a Taichi ndarray of m·(3k)²
        values laid out as ``elem_hess`` (left untouched); an array (written into ``elem_hess``).
    scale : float
        Factor of the blocks (the solver multiplies the gathered values by it).
    """

    __slots__ = ("source", "scale")

    def __init__(self, source=None, scale=1.0):
        self.source = source
        self.scale = float(scale)


class ElementStiffness:
    """A term's Hessian on linear tets as per-element stiffnesses C_e (the packed symmetric 9×9
    of :mod:`softsim.elements.products`, acting on the element's displacement gradient:
    K_e = B_eᵀ C_e B_e), for matrix-free products: the solver sums the C of all such terms once
    and applies them in one kernel per product.

    The values are made only when the solver asks (:meth:`values`), so that a body can compute a
    common sum in one pass instead (:meth:`SoftBody.stiffness_sum
    <softsim.body.SoftBody.stiffness_sum>`: its elasticity plus another stiffness). ``kind`` says
    what the values are: ``"elastic"`` (V ∂P/∂F of ``body`` at its positions) or ``"values"``
    (anything else).

    Parameters
    ----------
    source : Taichi ndarray or callable
        m·45 values (left untouched), or a function of no arguments that returns them.
    scale : float
        Factor of the stiffnesses.
    kind : {"values", "elastic"}
    body : SoftBody, optional
        The body of an ``"elastic"`` stiffness.
    """

    __slots__ = ("_source", "scale", "kind", "body")

    def __init__(self, source, scale=1.0, kind="values", body=None):
        if kind not in ("values", "elastic"):
            raise ValueError(f"unknown element stiffness kind {kind!r}")
        self._source = source
        self.scale = float(scale)
        self.kind, self.body = kind, body

    def values(self):
        """The m·45 packed values (computed on first use where ``source`` is a function)."""
        if callable(self._source):
            self._source = self._source()
        return self._source


class Assembled:
    """Hessian values already in the layout of the stiffness pattern the term was bound to
    (:meth:`~softsim.terms.base.Term` ``bind``), added as a whole: ``data += values``."""

    __slots__ = ("values",)

    def __init__(self, values):
        self.values = values
