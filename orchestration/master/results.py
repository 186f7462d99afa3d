"""The result file format: CSV, one row per communication point including t0.

The first column is ``time``, then one column per recorded variable named
``instance.variable`` (``plant.theta[1]``), quoted as RFC 4180 says where a name holds a comma,
a double quote or a line break. Reals are written in Python's shortest round-trip
form, so reading a file back gives the very float64 values recorded (FMI 3.0 Float32s in the
shortest form that reads back as the same Float32); Integers as integers, Booleans as 0 and 1,
Strings as CSV text, FMI 3.0 Binaries in hexadecimal. In memory a result is a numpy structured array with
the same field names (what :class:`~orchestration.master.recorders.TimeSeriesRecorder` records
and :func:`read_csv` returns), so two results compare column by column. The same result may
be written as Parquet (:mod:`.parquet`); :func:`.formats.read_result` reads either.

Rows are formatted a block at a time (:func:`csv_blocks`), so writing takes memory for one block,
not for the result (the writer that built every cell first took twelve times the result's size): a recorder streams them while the run goes (:mod:`.streams`).
:func:`write_csv` writes a whole result atomically (to a temporary file in the same folder,
then renamed), so an interrupted write leaves the previous file or none, never a truncated one.
A run that did not reach its stop is written by :func:`write_result` as ``NAME.partial.csv``
beside ``NAME.csv`` (and the stale file of the other kind is removed), so a partial result
never looks complete. :func:`check_output` refuses, before a run, a target that could not take
the result.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import secrets
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

__all__ = ["write_csv", "write_atomically", "write_result", "partial_path", "read_csv",
           "resample", "csv_header", "csv_blocks", "csv_text", "check_output", "temporary_path", "BLOCK_ROWS"]

#: Rows formatted (and parsed) at a time: the text of one block is what writing holds in memory.
BLOCK_ROWS = 1_000


def _cells(column: np.ndarray) -> list[str]:
    if column.dtype == np.bool_:
        return ["1" if v else "0" for v in column.tolist()]
    if column.dtype == np.float32:  # numpy's shortest repr of a float32 ("0.1", not 0.10000000149011612)
        return [str(v) for v in column]
    if column.dtype.kind == "f":
        return list(map(float.__repr__, column.astype(np.float64).tolist()))
    if column.dtype == object:
        return [v.hex() if isinstance(v, bytes) else str(v) for v in column.tolist()]
    return list(map(str, column.tolist()))  # integers


def _quoted(dtype: np.dtype) -> bool:
    """Whether rows of ``dtype`` go through the csv module (text columns: quoted as needed, CRLF
    line ends); numbers alone are joined directly (much faster, LF line ends)."""
    return any(dtype[name] == object for name in dtype.names)


def _check_names(dtype: np.dtype) -> tuple[str, ...]:
    names = dtype.names
    if not names or names[0] != "time":
        raise ValueError(f"the first result column must be 'time', got {names[:1] if names else names!r}")
    return names


def csv_header(dtype: np.dtype) -> str:
    """The header line of a result of ``dtype``, names quoted per RFC 4180 where needed."""
    names = _check_names(dtype)
    text = io.StringIO()
    csv.writer(text, **({} if _quoted(dtype) else {"lineterminator": "\n"})).writerow(names)
    return text.getvalue()


def csv_blocks(data: np.ndarray) -> Iterator[str]:
    """The lines of the rows of ``data``, :data:`BLOCK_ROWS` rows at a time."""
    for start in range(0, data.size, BLOCK_ROWS):
        yield csv_text(data[start:start + BLOCK_ROWS])


def csv_text(data: np.ndarray) -> str:
    """The lines of the rows of ``data`` (a structured array: a block of rows, see :func:`csv_blocks`)."""
    columns = [_cells(data[name]) for name in data.dtype.names]
    if _quoted(data.dtype):
        text = io.StringIO()
        csv.writer(text).writerows(zip(*columns))
        return text.getvalue()
    return "".join([",".join(row) + "\n" for row in zip(*columns)])


def write_csv(path: str | os.PathLike, data: np.ndarray) -> Path:
    """Write the structured array ``data`` (first field ``time``) as a result file, atomically;
    returns the path.

    The folder is created if missing.
    """
    header = csv_header(data.dtype)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(temporary: Path) -> None:
        with open(temporary, "x", newline="") as file:
            file.write(header)
            file.writelines(csv_blocks(data))

    return write_atomically(path, write)


def temporary_path(path: str | os.PathLike) -> Path:
    """A name beside ``path`` that no other process or call takes: ``.NAME.PID.RANDOM.tmp``."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def write_atomically(path: str | os.PathLike, write: Callable[[Path], object]) -> Path:
    """``write(temporary)`` a file beside ``path``, then move it to ``path`` in one step (a reader
    sees the old file or the new one, never half of one; the temporary is removed on failure)."""
    path = Path(path)
    temporary = temporary_path(path)
    try:
        write(temporary)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(temporary)
        raise
    return path


def partial_path(path: str | os.PathLike) -> Path:
    """Where an incomplete result meant for ``path`` goes:
    ``results/fsmc.csv`` -> ``results/fsmc.partial.csv``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.partial{path.suffix}")


def _refuse_target(path: Path, what: str) -> None:
    if path.is_dir():
        raise ValueError(f"{what} {path} is a directory")
    if os.path.lexists(path) and not path.is_file():
        raise ValueError(f"{what} {path} is not a regular file (a device, a fifo or a socket); "
                         "give the path of a file")


def check_output(path: str | os.PathLike, what: str = "the result file") -> Path:
    """Refuse (ValueError, one line) a result target that could not take the result: an existing
    directory, a path that is not a regular file (``/dev/null``, a fifo), or a folder where no
    file can be made (tried with a temporary file, which also holds for root). Neither ``path``
    nor its partial file is touched. Returns ``path``."""
    path = Path(path)
    for target in (path, partial_path(path)):
        _refuse_target(target, what)
    folder = path.parent
    while not folder.exists() and folder != folder.parent:   # made by the writer
        folder = folder.parent
    if not folder.is_dir():
        raise ValueError(f"{what} {path}: {folder} is not a directory")
    probe = temporary_path(folder / path.name)
    try:
        with open(probe, "x"):
            pass
    except OSError as exc:
        raise ValueError(f"{what} {path}: cannot write in {folder}: {exc.strerror or exc}") from None
    os.remove(probe)
    return path


def write_result(path: str | os.PathLike, data: np.ndarray, complete: bool) -> Path | None:
    """Write a run's result: to ``path`` if the run reached its stop, else to
    :func:`partial_path` of it; the other of the two files, left by an earlier run, is removed.
    A result without rows is not written (and both files are removed).

    Returns the path written, or None.
    """
    path = Path(path)
    target, stale = (path, partial_path(path)) if complete else (partial_path(path), path)
    for old in (stale,) if data.size else (stale, target):
        with contextlib.suppress(FileNotFoundError):
            os.remove(old)
    return write_csv(target, data) if data.size else None


def _row_chunks(reader: Iterator[list[str]], header: list[str], path, rows: int) -> Iterator[list[list[str]]]:
    chunk, number = [], 1
    for row in reader:
        number += 1
        if not row:
            continue
        if len(row) != len(header):
            raise ValueError(f"{path}, line {number}: {len(row)} values for {len(header)} columns")
        chunk.append(row)
        if len(chunk) == rows:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def _read_csv(path, text: set[int]) -> np.ndarray:
    """The file with the columns in ``text`` as text, the others as float64; raises _Textual(j)
    for a column j not in ``text`` with a cell that is not a number."""
    with open(path, newline="") as file:
        reader = csv.reader(file)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{path}: empty result file") from None
        fields = [(name, object if j in text else np.float64) for j, name in enumerate(header)]
        parts = []
        for chunk in _row_chunks(reader, header, path, 10 * BLOCK_ROWS):
            part = np.empty(len(chunk), dtype=fields)
            for j, cells in enumerate(zip(*chunk)):
                if j in text:
                    part[header[j]] = cells
                    continue
                try:
                    part[header[j]] = np.array(cells, dtype=np.float64)
                except ValueError:
                    raise _Textual(j) from None
            parts.append(part)
    return np.concatenate(parts) if parts else np.empty(0, dtype=fields)


class _Textual(Exception):
    def __init__(self, column: int):
        self.column = column


def read_csv(path: str | os.PathLike) -> np.ndarray:
    """A result file as a structured array: numeric columns as float64, others as text.

    Read a chunk of rows at a time (memory: the result, not its text)."""
    text: set[int] = set()
    while True:
        try:
            return _read_csv(path, text)
        except _Textual as textual:   # a column found to hold text: read again with it as text
            text.add(textual.column)


def resample(result: np.ndarray, times) -> np.ndarray:
    """``result`` (a structured array with a ``time`` field, e.g. the accepted points of an
    error-controlled run) on the grid ``times``: Real columns (float64, float32) interpolated
    linearly, the others (Integer, Boolean, String...) held from the last point at or before each time.

    Raises
    ------
    ValueError
        If ``times`` leaves the recorded span or ``result`` has no row.
    """
    times = np.asarray(times, dtype=np.float64)
    recorded = result["time"]
    if recorded.size == 0:
        raise ValueError("cannot resample a result without rows")
    if times.size and (times.min() < recorded[0] or times.max() > recorded[-1]):
        raise ValueError(f"the grid [{times.min():g}, {times.max():g}] leaves the recorded span "
                         f"[{recorded[0]:g}, {recorded[-1]:g}]")
    out = np.empty(times.size, dtype=result.dtype)
    out["time"] = times
    held = np.searchsorted(recorded, times, side="right") - 1
    for name in result.dtype.names[1:]:
        column = result[name]
        out[name] = np.interp(times, recorded, column) if column.dtype.kind == "f" else column[held]
    return out
