"""The result file format: CSV, one row per communication point including t0.

The first column is ``time``, then one column per recorded variable named
``instance.variable`` (``plant.theta[1]``). Reals are written in Python's shortest round-trip
form, so reading a file back gives the very float64 values recorded; Integers as integers,
Booleans as 0 and 1, Strings as CSV text. In memory a result is a numpy structured array with
the same field names (what :class:`~orchestration.master.recorders.TimeSeriesRecorder` records
and :func:`read_csv` returns), so two results compare column by column.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

__all__ = ["write_csv", "read_csv"]


def _cells(column: np.ndarray) -> list[str]:
    if column.dtype == np.bool_:
        return ["1" if v else "0" for v in column.tolist()]
    if column.dtype.kind == "f":
        return [float.__repr__(v) for v in column.astype(np.float64).tolist()]
    return [str(v) for v in column.tolist()]  # integers, text


def write_csv(path: str | os.PathLike, data: np.ndarray) -> Path:
    """Write the structured array ``data`` (first field ``time``) as a result file; returns the path.

    The folder is created if missing.
    """
    names = data.dtype.names
    if not names or names[0] != "time":
        raise ValueError(f"the first result column must be 'time', got {names[:1] if names else names!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = [_cells(data[name]) for name in names]
    with open(path, "w", newline="") as file:
        if any(data.dtype[name] == object for name in names):
            writer = csv.writer(file)
            writer.writerow(names)
            writer.writerows(zip(*columns))
        else:  # nothing to quote: join the cells directly (much faster)
            file.write(",".join(names) + "\n")
            file.writelines(",".join(row) + "\n" for row in zip(*columns))
    return path


def read_csv(path: str | os.PathLike) -> np.ndarray:
    """A result file as a structured array: numeric columns as float64, others as text."""
    with open(path, newline="") as file:
        reader = csv.reader(file)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{path}: empty result file") from None
        rows = [row for row in reader if row]
    for number, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise ValueError(f"{path}, line {number}: {len(row)} values for {len(header)} columns")
    columns = list(zip(*rows)) if rows else [()] * len(header)
    fields, values = [], []
    for name, cells in zip(header, columns):
        try:
            values.append(np.array([float(c) for c in cells], dtype=np.float64))
            fields.append((name, np.float64))
        except ValueError:
            values.append(np.array(cells, dtype=object))
            fields.append((name, object))
    out = np.empty(len(rows), dtype=fields)
    for (name, _), column in zip(fields, values):
        out[name] = column
    return out
