"""Observers: they watch an execution and never change it (libcosim's ``observer``).

An observer says which variables it needs (:meth:`Observer.variables`, asked once when the
execution is built, so they are read with the connected outputs in the same batched FMI
calls), and is then called at every communication point, t0 included. Provided:

* :class:`TimeSeriesRecorder`: every communication point into preallocated numpy arrays;
  :meth:`~TimeSeriesRecorder.result` gives a structured array (``time`` then
  ``instance.variable`` columns), :meth:`~TimeSeriesRecorder.write_csv` the CSV result file
  (one row per communication point including t0). With ``path`` the file is written at the
  end of every run, also when the run fails, so no recorded row is lost.
* :class:`ProgressObserver`: a progress bar, shown only when the stream is a terminal.
"""

from __future__ import annotations

import csv
import logging
import math
import os
import sys
import time as _time
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Sequence, TextIO

import numpy as np

from .system import RefLike, System, VariableRef

if TYPE_CHECKING:  # pragma: no cover
    from .execution import Execution

logger = logging.getLogger(__name__)


class Observer:
    """Base class of observers; every hook is a no-op, override the ones you need.

    Hooks are called in this order: :meth:`variables` (once, when the execution is built),
    :meth:`simulation_initialized` (after initialization), then for each ``run``:
    :meth:`run_started`, :meth:`communication_point` at every communication point (also at
    t0, with ``step == 0``, right after initialization), and :meth:`run_finished` (always,
    with the exception if the run failed).
    """

    def variables(self, system: System) -> Iterable[VariableRef]:
        """Variables this observer reads; they are read at every communication point."""
        return ()

    def simulation_initialized(self, execution: "Execution") -> None:
        """The FMUs are initialized; ``execution.signals`` holds the live values."""

    def run_started(self, execution: "Execution", stop_step: int) -> None:
        """``execution.run`` will advance to communication point ``stop_step``."""

    def communication_point(self, step: int, time: float) -> None:
        """Values at t_step = t0 + step*h are exchanged and readable in ``execution.signals``."""

    def run_finished(self, execution: "Execution", error: BaseException | None) -> None:
        """The run ended, normally (``error is None``) or with ``error``; FMUs are still loaded."""


_DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32, "String": object}
_RESULT_DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_, "String": object}


class TimeSeriesRecorder(Observer):
    """Record variables at every communication point into numpy arrays.

    Parameters
    ----------
    variables : sequence of str or VariableRef, optional
        ``"instance.variable"`` to record, in column order. Default: every output of every
        instance (system order, then modelDescription order). Inputs, locals and parameters
        may be listed too.
    path : path-like, optional
        CSV result file written at the end of every run, even a failed one.
    capacity : int, optional
        Initial number of rows; the arrays grow by doubling as needed.

    Notes
    -----
    The recorded value of a variable at t_k is the one the master exchanged at t_k: with
    Gauss-Seidel, feedthrough outputs already reflect the inputs set at t_k; with Jacobi,
    every output is the one read at t_k before any input was set.
    """

    def __init__(
        self,
        variables: Sequence[RefLike] | None = None,
        path: str | os.PathLike | None = None,
        capacity: int = 1024,
    ):
        self._requested = None if variables is None else [VariableRef.parse(v) for v in variables]
        if self._requested is not None and len(set(self._requested)) != len(self._requested):
            raise ValueError("a variable is listed twice in the recorder's variables")
        self.path = None if path is None else Path(path)
        self._capacity = max(int(capacity), 1)
        self._refs: list[VariableRef] = []
        self._kinds: list[str] = []
        self._n = 0
        self._time = np.empty(0)
        self._columns: list[tuple[str, int]] = []
        self._blocks: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    @property
    def columns(self) -> list[str]:
        """Column names: ``"time"``, then ``"instance.variable"``."""
        return ["time"] + [str(r) for r in self._refs]

    def __len__(self) -> int:
        return self._n

    def variables(self, system: System) -> list[VariableRef]:
        self._refs = system.outputs() if self._requested is None else list(self._requested)
        self._kinds = [system.variable(r).type for r in self._refs]
        return self._refs

    def simulation_initialized(self, execution: "Execution") -> None:
        signals = execution.signals
        self._columns = [signals.slot(ref) for ref in self._refs]  # (storage, slot) per column
        used = dict.fromkeys(storage for storage, _ in self._columns)
        self._n = 0
        self._time = np.empty(self._capacity)
        # a row keeps the whole live array of each storage: one contiguous copy per type and
        # step (cheaper than gathering the columns); result() picks the columns
        self._blocks = {}
        for storage in used:
            values = signals.arrays[storage]
            self._blocks[storage] = (values, np.empty((self._capacity, values.size), _DTYPES[storage]))
        self._copies = list(self._blocks.values())

    def communication_point(self, step: int, time: float) -> None:
        n = self._n
        if n == self._time.shape[0]:
            self._grow()
        self._time[n] = time
        copy = np.copyto
        for values, data in self._copies:
            copy(data[n], values)
        self._n = n + 1

    def _grow(self) -> None:
        size = 2 * self._time.shape[0]
        self._time = np.resize(self._time, size)
        self._blocks = {
            storage: (values, np.resize(data, (size, data.shape[1])))
            for storage, (values, data) in self._blocks.items()
        }
        self._copies = list(self._blocks.values())

    def run_finished(self, execution: "Execution", error: BaseException | None) -> None:
        if self.path is not None:
            self.write_csv(self.path)
            logger.info("wrote %d rows to %s", self._n, self.path)

    def result(self) -> np.ndarray:
        """The recorded rows as a structured array (fields ``time``, ``instance.variable``...).

        Real -> float64, Integer/Enumeration -> int32, Boolean -> bool, String -> object.
        """
        dtype = [("time", np.float64)] + [
            (str(ref), _RESULT_DTYPES["Integer" if kind == "Enumeration" else kind])
            for ref, kind in zip(self._refs, self._kinds)
        ]
        out = np.empty(self._n, dtype=dtype)
        out["time"] = self._time[: self._n]
        for name, (storage, slot) in zip(out.dtype.names[1:], self._columns):
            column = self._blocks[storage][1][: self._n, slot]
            out[name] = column != 0 if storage == "Boolean" else column
        return out

    def write_csv(self, path: str | os.PathLike) -> None:
        """Write the rows recorded so far to ``path`` (see :func:`write_csv`)."""
        write_csv(path, self.result())


def write_csv(path: str | os.PathLike, data: np.ndarray) -> None:
    """Write a structured array as a CSV result file: a header of field names, one line per row.

    Reals are written in Python's shortest round-trip form (reading the file back gives the
    same float64), Integers as integers, Booleans as 0/1. Numeric data goes through the
    project's result-file writer, :func:`orchestration.results.write_csv`, so co-simulation and
    reference files are written alike; String columns, which it does not take, are written
    here in the same format.
    """
    names = data.dtype.names
    columns = [data[name].tolist() for name in names]  # Python floats, ints, bools, strs
    if all(data.dtype[name] != object for name in names):
        try:
            from .results import write_csv as write_result
        except ImportError:  # pragma: no cover - results.py is optional for the master
            write_result = None
        if write_result is not None:
            write_result(path, names, zip(*columns))
            return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = [[int(v) for v in c] if data.dtype[n] == np.bool_ else c for n, c in zip(names, columns)]
    with open(path, "w", newline="") as file:
        writer = csv.writer(file)  # str(float) is the shortest round-trip repr
        writer.writerow(names)
        writer.writerows(zip(*columns))


class ProgressObserver(Observer):
    """A one-line progress bar with the simulated time and the real-time factor.

    Parameters
    ----------
    stream : text stream, optional
        Where to draw (default ``sys.stdout``).
    enabled : bool, optional
        Default: only if ``stream`` is a terminal (so logs and pipes stay clean).
    updates : int, optional
        How many times the bar is redrawn over a run (default 100).
    width : int, optional
        Width of the bar in characters.
    """

    def __init__(self, stream: TextIO | None = None, enabled: bool | None = None, updates: int = 100, width: int = 30):
        self.stream = stream
        self.enabled = enabled
        self.updates = max(int(updates), 1)
        self.width = width
        self._next = math.inf

    def _is_enabled(self) -> bool:
        stream = self.stream if self.stream is not None else sys.stdout
        if self.enabled is not None:
            return self.enabled
        isatty = getattr(stream, "isatty", None)
        return bool(isatty and isatty())

    def run_started(self, execution: "Execution", stop_step: int) -> None:
        self._active = self._is_enabled()
        self._first = execution.step_count
        self._stop = stop_step
        self._start = execution.start
        self._h = execution.step_size
        self._every = max((stop_step - self._first) // self.updates, 1)
        self._next = self._first + self._every if self._active else math.inf
        self._wall = _time.perf_counter()

    def communication_point(self, step: int, time: float) -> None:
        if step >= self._next:
            self._draw(step, time)
            self._next = step + self._every

    def _draw(self, step: int, time: float) -> None:
        total = max(self._stop - self._first, 1)
        fraction = min(max((step - self._first) / total, 0.0), 1.0)
        filled = int(round(fraction * self.width))
        wall = _time.perf_counter() - self._wall
        simulated = (step - self._first) * self._h
        speed = f"  {simulated / wall:5.2f}x real time" if wall > 0 else ""
        bar = "#" * filled + "." * (self.width - filled)
        stream = self.stream if self.stream is not None else sys.stdout
        stream.write(f"\r[{bar}] {100 * fraction:5.1f}%  t = {time:.4g} s{speed}")
        stream.flush()

    def run_finished(self, execution: "Execution", error: BaseException | None) -> None:
        if getattr(self, "_active", False):
            self._draw(execution.step_count, execution.time)
            stream = self.stream if self.stream is not None else sys.stdout
            stream.write("\n")
            stream.flush()
        self._next = math.inf
