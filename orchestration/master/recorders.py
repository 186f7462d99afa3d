"""Recording a run: every communication point into a fixed-size chunk of numpy rows, handed on
to a streaming result file (:mod:`.streams`) and, on request, kept in memory."""

from __future__ import annotations

import logging
import os
import time as _time
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .fmi import STORAGES
from .interrupt import deferred_interrupt
from .observers import Observer
from .refs import RefLike, VariableRef
from .formats import FORMATS, open_stream, read_result
from .results import write_csv
from .streams import ResultStream

if TYPE_CHECKING:  # pragma: no cover
    from .exchange import Reader, Signals
    from .system import System

__all__ = ["TimeSeriesRecorder", "CHUNK_ROWS", "FLUSH_SECONDS"]

logger = logging.getLogger(__name__)

#: Rows of a recorder's chunk: a full chunk goes to the result file.
CHUNK_ROWS = 10_000
#: Wall time [s] after which the rows of a chunk that is not full go to the result file too.
FLUSH_SECONDS = 1.0


def _result_dtype(storage: str):
    """The result column's dtype for values of ``storage``: its own, Booleans as bool."""
    return np.bool_ if STORAGES[storage].boolean else STORAGES[storage].dtype


class TimeSeriesRecorder(Observer):
    """Record variables at every communication point.

    The rows go into a chunk of ``capacity`` rows (numpy arrays); a full chunk, and at least once
    every ``flush_seconds`` of wall time what the chunk holds, is appended to the result file
    (``path``) and flushed, so that memory does not grow with the run and a process that dies
    leaves its rows on disk.

    Parameters
    ----------
    variables : sequence of str or VariableRef, optional
        ``"instance.variable"`` to record, in column order. Default: every output of every
        instance (system order, then modelDescription order), but FMI 3.0 arrays and clocks,
        which the master cannot read (a warning names them). Inputs, locals and parameters
        may be listed too.
    path : path-like, optional
        The result file. During a run the rows stream to ``NAME.partial.csv``
        (:func:`~.results.partial_path`), renamed to ``path`` when the run reaches its stop; a
        run that failed or was interrupted leaves the partial file with every row it computed.
    format : {"csv", "parquet"}, optional
        Default: from ``path``'s suffix (``.parquet`` -> Parquet), else CSV.
    keep : bool, optional
        Keep every row in memory too, for :meth:`result` (the default). With a ``path``,
        ``keep=False`` holds one chunk only, whatever the run's length (what the command lines
        do), and :meth:`result` reads the file back.
    capacity : int, optional
        Rows of the chunk: held in memory before they are handed on (default :data:`CHUNK_ROWS`).
    flush_seconds : float, optional
        Wall time after which a chunk that is not full is handed on (default :data:`FLUSH_SECONDS`).

    Notes
    -----
    The recorded value of a variable at t_k is the one the master exchanged at t_k: with
    Gauss-Seidel, feedthrough outputs already reflect the inputs set at t_k, and a recorded
    input is the value set at t_k; with Jacobi, every variable is read at t_k before any input
    was set, so a recorded input is the value set at t_{k-1} (at t0: the one of
    initialization mode).

    A loop that fills rows itself (a compiled stepping loop) writes rows ``[n, n + room())`` of
    ``_time`` and ``_buffers`` (the layout of the :class:`~.exchange.Reader`'s buffers, ``n =
    _n``) and then calls :meth:`filled`; the arrays stay the same objects for the whole
    execution, ``_n`` drops back to 0 when the chunk is handed on.
    """

    def __init__(self, variables: Sequence[RefLike] | None = None, path: str | os.PathLike | None = None,
                 capacity: int = CHUNK_ROWS, *, format: str | None = None, keep: bool = True,
                 flush_seconds: float = FLUSH_SECONDS):
        self._requested = None if variables is None else [VariableRef.parse(v) for v in variables]
        if self._requested is not None and len(set(self._requested)) != len(self._requested):
            raise ValueError("a variable is listed twice in the recorder's variables")
        self.path = None if path is None else Path(path)
        if format is not None and format not in FORMATS:
            raise ValueError(f"format {format!r}: expected one of {', '.join(FORMATS)}")
        self.format = format
        self.keep = bool(keep) or self.path is None
        self._chunk = max(int(capacity), 1)
        self._flush_seconds = float(flush_seconds)
        self._refs: list[VariableRef] = []
        self._storages: list[str] = []
        self._reader: "Reader | None" = None
        self._buffers: list[np.ndarray] = []
        self._time = np.empty(0)
        self._n = 0           # rows in the chunk
        self._handed = 0      # rows handed on before them
        self._handed_last: float | None = None   # the time of the last of those
        self._kept: list[np.ndarray] = []
        self._stream: ResultStream | None = None
        self._due = float("inf")
        self.written: Path | None = None

    @property
    def columns(self) -> list[str]:
        """Column names: ``"time"``, then ``"instance.variable"``."""
        return ["time"] + [str(r) for r in self._refs]

    def __len__(self) -> int:
        return self._handed + self._n

    @property
    def last_time(self) -> float | None:
        """The time of the last row recorded (None before the first)."""
        return float(self._time[self._n - 1]) if self._n else self._handed_last

    def variables(self, system: "System") -> list[VariableRef]:
        if self._requested is None:
            outputs = system.outputs()
            skipped = [r for r in outputs if system.component(r.instance).unsupported(r.name)]
            if skipped:
                logger.warning("not recorded (arrays or clocks, which the master cannot read): %s",
                               ", ".join(map(str, skipped)))
            self._refs = [r for r in outputs if r not in skipped]
        else:
            self._refs = list(self._requested)
        # None for a type the master cannot read: the Execution refuses it, naming it
        self._storages = [system.component(r.instance).fmi.storages.get(system.variable(r).type) for r in self._refs]
        return self._refs

    def _dtype(self) -> np.dtype:
        return np.dtype([("time", np.float64)] + [(str(ref), _result_dtype(storage))
                                                  for ref, storage in zip(self._refs, self._storages)])

    def simulation_initialized(self, values: "Signals") -> None:
        reader = self._reader
        # an execution reset and run again keeps its signals: the reader and the chunk's buffers are kept too
        # (the chunk is scratch: the rows handed on are copies)
        if reader is None or reader.signals is not values or reader.refs != tuple(self._refs):
            self._reader = values.reader(self._refs)
            self._buffers = self._reader.allocate(self._chunk)
            self._time = np.empty(self._chunk)
        self._n = self._handed = 0
        self._handed_last = None
        self._kept = []
        if self.path is not None:
            if self._stream is not None:   # an earlier execution's, not finished (its initialization failed)
                self._stream.finish(complete=False)
            self._stream = open_stream(self.path, self._dtype(), self.format)
            self._due = _time.monotonic() + self._flush_seconds

    @property
    def reader(self) -> "Reader":
        """How a row is read (after initialization): one buffer per :attr:`~.exchange.Reader.sources`."""
        return self._reader

    # ------------------------------------------------------------------ rows
    def communication_point(self, step: int, time: float) -> None:
        n = self._n
        self._time[n] = time
        self._reader.read_into(self._buffers, n)
        self._n = n = n + 1
        if n == self._chunk or (self._stream is not None and _time.monotonic() >= self._due):
            self._hand_on()

    def room(self) -> int:
        """Rows free in the chunk: a loop that fills rows itself may write that many rows from
        the first free one (:meth:`free_rows`), then call :meth:`filled`."""
        return self._chunk - self._n

    def free_rows(self) -> tuple[np.ndarray, list[np.ndarray], int]:
        """Where another writer fills rows: the time column, the buffers (one per
        :attr:`~.exchange.Reader.sources` of :attr:`reader`) and the index of the first free row."""
        return self._time, self._buffers, self._n

    def filled(self, rows: int, last_step: int, last_time: float) -> None:
        """``rows`` rows after ``_n`` were written by someone else, the last one at communication
        point ``last_step`` (time ``last_time``, which that row's time must be); they are handed
        on if the chunk is full or a flush is due."""
        if not 0 <= rows <= self.room():
            raise ValueError(f"filled({rows}) with {self.room()} rows free in the chunk")
        if rows == 0:
            return
        if self._time[self._n + rows - 1] != last_time:
            raise ValueError(f"filled({rows}, {last_step}, {last_time!r}): the last row filled has time "
                             f"{float(self._time[self._n + rows - 1])!r}")
        self._n += rows
        if self._n == self._chunk or (self._stream is not None and _time.monotonic() >= self._due):
            self._hand_on()

    def _chunk_rows(self) -> np.ndarray:
        """Rows ``[0, _n)`` of the chunk as a structured array (a copy)."""
        n = self._n
        out = np.empty(n, dtype=self._dtype())
        out["time"] = self._time[:n]
        if self._reader is not None:
            for j, name in enumerate(out.dtype.names[1:]):
                out[name] = self._reader.column(self._buffers, j, n)
        return out

    def _hand_on(self) -> None:
        """The chunk's rows to the file (appended, flushed) and to memory if kept; the chunk is empty again."""
        if self._n:
            rows = self._chunk_rows()
            if self._stream is not None:
                self._stream.append(rows)
            if self.keep:
                self._kept.append(rows)
            self._handed += self._n
            self._handed_last = float(self._time[self._n - 1])
            self._n = 0
        if self._stream is not None:
            self._due = _time.monotonic() + self._flush_seconds

    def run_finished(self, step: int, time: float, error: BaseException | None) -> None:
        # a signal now waits until the file is complete (a second one stops at once)
        with deferred_interrupt():
            self._hand_on()
            if self._stream is not None:
                self.written = self._stream.finish(complete=error is None)
                if self.written is not None:
                    logger.info("wrote %d rows to %s", len(self), self.written)

    # ------------------------------------------------------------------ the result
    def result(self) -> np.ndarray:
        """The recorded rows as a structured array (fields ``time``, ``instance.variable``...).

        Real -> float64, Integer/Enumeration -> int32, Boolean -> bool, String -> object; the
        FMI 3.0 types as their C types (Float32 -> float32, Int8 -> int8, ..., an Enumeration
        -> int64), Binary -> object (bytes). A recorder that does not keep its rows (``keep=False``)
        reads them back from its file, in the types of :func:`~.results.read_result`.
        """
        if not self.keep and len(self):
            if self._stream is not None:
                self._stream.flush()
            return read_result(self._stream.path if self._stream is not None else self.written)
        pending = [self._chunk_rows()] if self._n or not self._kept else []
        return np.concatenate(self._kept + pending) if len(self._kept) + len(pending) > 1 else (self._kept + pending)[0]

    def write_csv(self, path: str | os.PathLike) -> Path:
        """Write the rows recorded so far to ``path`` (the format of :mod:`orchestration.master.results`)."""
        return write_csv(path, self.result())
