"""Result files written while the run goes: rows appended a chunk at a time to
``NAME.partial.csv`` (or ``.parquet``), renamed to ``NAME`` when the run is complete.

A stream takes a chunk of rows (:meth:`ResultStream.append`), writes it and flushes it to the
operating system at once, so a process that dies (a segfault, ``abort``, ``exit()``, SIGKILL)
leaves every row handed on in the partial file. CSV lines are those of :mod:`.results`, byte for
byte; Parquet (:mod:`.parquet`) writes one row group per chunk, and its footer only at the end
(a Parquet file of a process that died cannot be read: choose CSV where that matters).

The partial file is locked while it is written (``flock``, where the system has it): a second
run writing the same result is refused in one line, while a partial file that a dead process
left is taken over.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import BinaryIO

import numpy as np

from .results import csv_blocks, csv_header, partial_path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: no lock
    fcntl = None

__all__ = ["ResultStream", "CsvStream"]


def _locked(path: Path) -> BinaryIO:
    """``path`` opened for writing, empty, and locked against other processes."""
    file = open(path, "a+b")
    if fcntl is not None:
        try:
            fcntl.flock(file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            file.close()
            raise ValueError(f"{path} is being written by another run (give that run's result another name)") \
                from None
    file.truncate(0)
    return file


class ResultStream:
    """A result file being written: :meth:`append` chunks of rows, then :meth:`finish`.

    Parameters
    ----------
    path : path-like
        The complete file's name; the rows go to :func:`~.results.partial_path` of it until then.
    dtype : numpy dtype
        The rows' structured dtype (first field ``time``).
    """

    def __init__(self, path: str | os.PathLike, dtype: np.dtype):
        self.target = Path(path)
        self.partial = partial_path(self.target)
        self.dtype = np.dtype(dtype)
        self.rows = 0
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self._file: BinaryIO | None = _locked(self.partial)
        with contextlib.suppress(FileNotFoundError):   # an earlier run's: this run's result replaces it
            os.remove(self.target)
        self._start(self._file)
        self.path = self.partial

    # what a format does
    def _start(self, file: BinaryIO) -> None:
        """Begin a file (the header)."""

    def _write(self, file: BinaryIO, rows: np.ndarray) -> None:
        raise NotImplementedError

    def _end(self, file: BinaryIO) -> None:
        """End a file (a footer)."""

    def _resume(self, file: BinaryIO) -> None:
        """Go on writing a file that was ended (a complete result that a further run extends)."""
        raise NotImplementedError

    # the stream
    def append(self, rows: np.ndarray) -> None:
        """Write ``rows`` (a structured array of the stream's dtype) and flush them to the system."""
        if self._file is None:
            self._reopen()
        self._write(self._file, rows)
        self._file.flush()
        self.rows += rows.size

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def _reopen(self) -> None:
        os.replace(self.target, self.partial)
        self._file = open(self.partial, "r+b")
        if fcntl is not None:
            fcntl.flock(self._file.fileno(), fcntl.LOCK_EX)
        self._resume(self._file)
        self.path = self.partial

    def finish(self, complete: bool) -> Path | None:
        """Close the file: renamed to its name if ``complete``, else left as the partial file; a
        result without rows is removed. Returns the path of the file, or None. A later
        :meth:`append` goes on with the same file (a run continued)."""
        if self._file is None:
            return self.path
        file, self._file = self._file, None
        try:
            self._end(file)
            file.flush()
            if fcntl is None:   # Windows renames no open file (and there is no lock to hold)
                file.close()
            if not self.rows:
                os.remove(self.partial)
                self.path = None
            elif complete:
                os.replace(self.partial, self.target)   # still locked: no other run takes it over meanwhile
                self.path = self.target
        finally:
            file.close()
        return self.path


class CsvStream(ResultStream):
    """A CSV result (:mod:`.results`' lines)."""

    def _start(self, file: BinaryIO) -> None:
        file.write(csv_header(self.dtype).encode())
        file.flush()

    def _write(self, file: BinaryIO, rows: np.ndarray) -> None:
        for text in csv_blocks(rows):
            file.write(text.encode())

    def _resume(self, file: BinaryIO) -> None:
        file.seek(0, os.SEEK_END)
