"""The result formats, CSV (:mod:`.results`) and Parquet (:mod:`.parquet`): which one a path
means, a stream of either (:func:`open_stream`) and reading either back (:func:`read_result`).

pyarrow is imported only when a Parquet file is written or read.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .results import read_csv
from .streams import CsvStream, ResultStream

__all__ = ["FORMATS", "format_of", "result_name", "open_stream", "read_result"]

#: The result formats: their names and the suffix of their files.
FORMATS = {"csv": ".csv", "parquet": ".parquet"}


def format_of(path: str | os.PathLike, format: str | None = None) -> str:
    """``format`` if given, else the format of ``path``'s suffix (CSV for any other suffix)."""
    if format is not None:
        if format not in FORMATS:
            raise ValueError(f"result format {format!r}: expected one of {', '.join(FORMATS)}")
        return format
    return "parquet" if Path(path).suffix.lower() == FORMATS["parquet"] else "csv"


def result_name(stem: str, format: str) -> str:
    """The file name of a result ``stem`` in ``format``: ``fsmc`` -> ``fsmc.parquet``."""
    return stem + FORMATS[format]


def open_stream(path: str | os.PathLike, dtype: np.dtype, format: str | None = None) -> ResultStream:
    """A stream of ``format`` (default: :func:`format_of` ``path``) to ``path``."""
    if format_of(path, format) == "parquet":
        from .parquet import ParquetStream   # pyarrow, only for Parquet
        return ParquetStream(path, dtype)
    return CsvStream(path, dtype)


def read_result(path: str | os.PathLike) -> np.ndarray:
    """A result file, CSV (:func:`~.results.read_csv`: numbers as float64) or Parquet (a
    ``.parquet`` file: :func:`~.parquet.read_parquet`, every column in the type it was recorded in)."""
    if format_of(path) == "parquet":
        from .parquet import read_parquet   # pyarrow, only for Parquet
        return read_parquet(path)
    return read_csv(path)
