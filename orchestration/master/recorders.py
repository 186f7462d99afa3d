"""Recording a run: every communication point into numpy arrays, and the CSV result file."""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .fmi import STORAGES
from .observers import Observer
from .refs import RefLike, VariableRef
from .results import write_csv, write_result

if TYPE_CHECKING:  # pragma: no cover
    from .exchange import Reader, Signals
    from .system import System

__all__ = ["TimeSeriesRecorder"]

logger = logging.getLogger(__name__)


def _result_dtype(storage: str):
    """The result column's dtype for values of ``storage``: its own, Booleans as bool."""
    return np.bool_ if STORAGES[storage].boolean else STORAGES[storage].dtype


class TimeSeriesRecorder(Observer):
    """Record variables at every communication point into numpy arrays.

    Parameters
    ----------
    variables : sequence of str or VariableRef, optional
        ``"instance.variable"`` to record, in column order. Default: every output of every
        instance (system order, then modelDescription order), but FMI 3.0 arrays and clocks,
        which the master cannot read (a warning names them). Inputs, locals and parameters
        may be listed too.
    path : path-like, optional
        CSV result file written at the end of every run; a run that failed or was interrupted
        writes its rows to ``NAME.partial.csv`` instead (:func:`~.results.write_result`).
    capacity : int, optional
        Initial number of rows; the arrays grow by doubling as needed.

    Notes
    -----
    The recorded value of a variable at t_k is the one the master exchanged at t_k: with
    Gauss-Seidel, feedthrough outputs already reflect the inputs set at t_k, and a recorded
    input is the value set at t_k; with Jacobi, every variable is read at t_k before any input
    was set, so a recorded input is the value set at t_{k-1} (at t0: the one of
    initialization mode).
    """

    def __init__(self, variables: Sequence[RefLike] | None = None, path: str | os.PathLike | None = None,
                 capacity: int = 1024):
        self._requested = None if variables is None else [VariableRef.parse(v) for v in variables]
        if self._requested is not None and len(set(self._requested)) != len(self._requested):
            raise ValueError("a variable is listed twice in the recorder's variables")
        self.path = None if path is None else Path(path)
        self._capacity = max(int(capacity), 1)
        self._refs: list[VariableRef] = []
        self._storages: list[str] = []
        self._reader: "Reader | None" = None
        self._buffers: list[np.ndarray] = []
        self._time = np.empty(0)
        self._n = 0

    @property
    def columns(self) -> list[str]:
        """Column names: ``"time"``, then ``"instance.variable"``."""
        return ["time"] + [str(r) for r in self._refs]

    def __len__(self) -> int:
        return self._n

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

    def simulation_initialized(self, values: "Signals") -> None:
        self._reader = values.reader(self._refs)
        self._buffers = self._reader.allocate(self._capacity)
        self._time = np.empty(self._capacity)
        self._n = 0

    @property
    def reader(self) -> "Reader":
        """How a row is read (after initialization): one buffer per :attr:`~.exchange.Reader.sources`."""
        return self._reader

    def room(self) -> int:
        """Rows free in the buffers, which another writer (the compiled loop) may fill from row
        ``len(self)`` on, then tell :meth:`filled`."""
        return self._time.shape[0] - self._n

    def filled(self, rows: int, last_step: int, last_time: float) -> None:
        """``rows`` more rows were written into the buffers, the last one of communication point
        ``last_step`` at ``last_time``; full buffers grow."""
        self._n += rows
        if self._n == self._time.shape[0]:
            self._grow()

    def communication_point(self, step: int, time: float) -> None:
        n = self._n
        if n == self._time.shape[0]:
            self._grow()
        self._time[n] = time
        self._reader.read_into(self._buffers, n)
        self._n = n + 1

    def _grow(self) -> None:
        size = 2 * self._time.shape[0]
        self._time = np.resize(self._time, size)
        self._buffers = [np.resize(b, (size, b.shape[1])) for b in self._buffers]

    def run_finished(self, step: int, time: float, error: BaseException | None) -> None:
        if self.path is not None:
            written = write_result(self.path, self.result(), complete=error is None)
            logger.info("wrote %d rows to %s", self._n, written)

    def result(self) -> np.ndarray:
        """The recorded rows as a structured array (fields ``time``, ``instance.variable``...).

        Real -> float64, Integer/Enumeration -> int32, Boolean -> bool, String -> object; the
        FMI 3.0 types as their C types (Float32 -> float32, Int8 -> int8, ..., an Enumeration
        -> int64), Binary -> object (bytes).
        """
        dtype = [("time", np.float64)] + [(str(ref), _result_dtype(storage))
                                          for ref, storage in zip(self._refs, self._storages)]
        out = np.empty(self._n, dtype=dtype)
        out["time"] = self._time[: self._n]
        if self._reader is not None:
            for j, name in enumerate(out.dtype.names[1:]):
                out[name] = self._reader.column(self._buffers, j, self._n)
        return out

    def write_csv(self, path: str | os.PathLike) -> Path:
        """Write the rows recorded so far to ``path`` (the format of :mod:`orchestration.master.results`)."""
        return write_csv(path, self.result())
