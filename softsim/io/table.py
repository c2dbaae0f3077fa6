"""CSV tables of a scene's results: one header line of column names, one row per record; integer
columns (Newton iterations, phase numbers) written as integers, the others as ``np.savetxt``
writes floats (``%.18e``: exact round trip).
"""
from pathlib import Path

import numpy as np

#: Column names written as integers unless the caller names others.
INTEGER_COLUMNS = ("newton_iterations",)


def write_csv_table(path, rows, header: str, integer_columns=INTEGER_COLUMNS) -> Path:
    """Write ``rows`` ((n, c) numbers) to ``path`` under ``header`` (``c`` comma-separated names).

    Raises
    ------
    ValueError
        The header does not name every column, or an integer column holds a non-integral value.
    """
    table = np.atleast_2d(np.asarray(rows, dtype=float))
    names = [name.strip() for name in header.split(",")]
    if table.shape[1] != len(names):
        raise ValueError(f"{Path(path).name}: the header names {len(names)} columns, the rows have {table.shape[1]}")
    integer = [name in integer_columns for name in names]
    for name, column, is_integer in zip(names, table.T, integer):
        if is_integer and not np.all(column == np.round(column)):
            bad = column[column != np.round(column)][:3]
            raise ValueError(f"{Path(path).name}: column {name} must hold integers, got {bad}")
    np.savetxt(path, table, delimiter=",", comments="", header=header,
               fmt=["%d" if is_integer else "%.18e" for is_integer in integer])
    return Path(path)
