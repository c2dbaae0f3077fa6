"""Sparsity patterns of a term's Hessian, and the forms its values take.

Every pattern lists the upper-triangle entries (``rows <= cols``, global dofs ``3 v + axis``) the
Hessian may fill, as ``rows`` / ``cols`` (the assembler builds the stiffness pattern from them and
the contract test checks that every non-zero lies in them). :meth:`Pattern.take` turns the
values :meth:`~softsim.terms.base.Term.hessian` returns into one value per listed entry.
"""
import numpy as np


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
            m, n, k = len(self.tets), self.n_dofs, 3 * self.tets.shape[1]
            ldof = (3 * self.tets[:, :, None] + np.arange(3)).reshape(m, k)
            R = np.repeat(ldof, k, axis=1).ravel()
            C = np.tile(ldof, (1, k)).ravel()
            up = R <= C
            keys = np.unique(R[up] * n + C[up])
            self._rows, self._cols = keys // n, keys % n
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
