"""Result files (interfaces.md): CSV, one row per communication point including t0,
first column ``time``, then one column per output as ``instance.variable``.

The same writer serves the co-simulation recorder and the monolithic reference, so
two result files can be compared column by column.
"""
from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np


def write_csv(path: str | os.PathLike, columns: Sequence[str], rows: Iterable[Sequence[float]]) -> Path:
    """Write ``rows`` under the header ``columns`` (the first must be ``time``).

    Floats are written with 17 significant digits, so a file read back holds the
    very numbers that were computed. Booleans are written as 0 / 1.
    """
    columns = list(columns)
    if not columns or columns[0] != "time":
        raise ValueError(f"the first result column must be 'time', got {columns[:1]!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    formatters = None
    with open(path, "w", newline="") as f:
        f.write(",".join(columns) + "\n")
        for row in rows:
            if len(row) != len(columns):
                raise ValueError(f"a result row has {len(row)} values for {len(columns)} columns")
            if formatters is None:   # one formatter a column, chosen from the first row
                formatters = [_formatter(v) for v in row]
            try:
                f.write(",".join([fmt(v) for fmt, v in zip(formatters, row)]) + "\n")
            except (TypeError, ValueError):
                f.write(",".join([_format(v) for v in row]) + "\n")
    return path


def _formatter(value):
    if isinstance(value, (bool, np.bool_)):
        return _format
    if isinstance(value, float):
        return float.__repr__
    return _format


def _format(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return repr(float(value))


def read_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a result file into ``{column name: float array}`` (column order kept)."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{path}: empty result file") from None
        data = [[float(v) for v in row] for row in reader if row]
    array = np.array(data, dtype=float).reshape(len(data), len(header))
    return {name: array[:, i] for i, name in enumerate(header)}

