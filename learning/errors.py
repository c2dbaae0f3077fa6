"""Exceptions raised by :mod:`learning`. Each names the problem in its message."""


class DataError(ValueError):
    """A trajectory file or array is unusable: missing column, NaN, wrong units, bad step order, ...

    The message names the file and, where it applies, the line (1-based, header = line 1) and
    the column.
    """
