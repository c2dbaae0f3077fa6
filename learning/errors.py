"""Exceptions raised by :mod:`learning`. Each names the problem in its message."""


class DataError(ValueError):
    """A trajectory file or array is unusable: missing column, NaN, wrong units, bad step order, ...

    The message names the file and, where it applies, the line (1-based, header = line 1) and
    the column.
    """


class LatticeSizeError(ValueError):
    """An RBF lattice (or its sparse evaluation) would need more memory than the configured limit.

    The message names the node count (or the neighbourhood size), the memory it would need, the
    limit, and how to raise it (:data:`learning.rbf.MAX_NODES`, the ``max_nodes`` argument of
    :class:`learning.rbf.RBFLattice`, or :data:`learning.rbf.MAX_STENCIL_BYTES`).
    """
