"""The result as Parquet: the columns of the CSV format (:mod:`.results`) in their own types, one
row group per chunk of rows written (:class:`ParquetStream`), read back by :func:`read_parquet`.

Each column keeps the type it was recorded in (float64, int32, bool, float32, ..., text as
strings, FMI 3.0 Binaries as binary), so a file reads back as the very array recorded. The
footer that indexes the row groups is written when the file is closed: a process killed while it
writes leaves a partial file that Parquet readers refuse (CSV keeps every line).

pyarrow is imported only by this module, which the master loads only for a Parquet file.
"""

from __future__ import annotations

import os
from typing import BinaryIO

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .streams import ResultStream

__all__ = ["ParquetStream", "read_parquet"]


def _arrow_type(dtype: np.dtype, values: np.ndarray) -> pa.DataType:
    if dtype != object:
        return pa.from_numpy_dtype(dtype)
    return pa.binary() if values.size and isinstance(values[0], bytes) else pa.string()


def _schema(dtype: np.dtype, sample: np.ndarray | None = None) -> pa.Schema:
    fields = []
    for name in dtype.names:
        values = sample[name] if sample is not None else np.empty(0, dtype=dtype[name])
        fields.append(pa.field(name, _arrow_type(dtype[name], values)))
    return pa.schema(fields)


def _table(rows: np.ndarray, schema: pa.Schema) -> pa.Table:
    return pa.Table.from_arrays([pa.array(rows[name], type=field.type) for name, field in zip(rows.dtype.names, schema)],
                                schema=schema)


class ParquetStream(ResultStream):
    """A Parquet result, one row group per :meth:`append`."""

    _writer: pq.ParquetWriter | None = None
    _schema: pa.Schema | None = None

    def _open_writer(self, file: BinaryIO, rows: np.ndarray) -> None:
        self._schema = _schema(self.dtype, rows)
        self._writer = pq.ParquetWriter(pa.PythonFile(file, mode="w"), self._schema)

    def _write(self, file: BinaryIO, rows: np.ndarray) -> None:
        if self._writer is None:
            self._open_writer(file, rows)
        self._writer.write_table(_table(rows, self._schema))

    def _end(self, file: BinaryIO) -> None:
        if self._writer is None and not self.rows:
            return
        if self._writer is None:   # pragma: no cover - rows were written, so there is a writer
            raise AssertionError("rows without a Parquet writer")
        self._writer.close()
        self._writer = None

    def _resume(self, file: BinaryIO) -> None:
        """A complete file continued: its row groups copied into a new writer (one at a time)."""
        file.seek(0)
        earlier = pq.ParquetFile(pa.BufferReader(file.read()))
        file.seek(0)
        file.truncate(0)
        self._writer = pq.ParquetWriter(pa.PythonFile(file, mode="w"), earlier.schema_arrow)
        self._schema = earlier.schema_arrow
        for group in range(earlier.num_row_groups):
            self._writer.write_table(earlier.read_row_group(group))


def _column(table: pa.Table, name: str, dtype: np.dtype) -> np.ndarray:
    column = table.column(name)
    if dtype == object:
        return np.array(column.to_pylist(), dtype=object)
    return column.to_numpy()


def read_parquet(path: str | os.PathLike) -> np.ndarray:
    """A Parquet result file as a structured array, each column in the type it was written in."""
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise ValueError(f"{path}: not a readable Parquet result ({exc})") from None
    dtype = np.dtype([(field.name, object if pa.types.is_string(field.type) or pa.types.is_binary(field.type)
                       else field.type.to_pandas_dtype()) for field in table.schema])
    if not dtype.names or dtype.names[0] != "time":
        raise ValueError(f"{path}: the first column is not 'time'")
    out = np.empty(table.num_rows, dtype=dtype)
    for name in dtype.names:
        out[name] = _column(table, name, dtype[name])
    return out

