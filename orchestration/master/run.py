"""One call that runs a system and returns its recorded result."""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

from .algorithms import Algorithm
from .execution import Execution
from .observers import Observer, ProgressObserver
from .recorders import TimeSeriesRecorder
from .refs import RefLike
from .system import System

__all__ = ["simulate"]


def simulate(
    system: System,
    stop: float,
    *,
    start: float = 0.0,
    step: float = 1e-3,
    algorithm: str | Algorithm = "ordered",
    variables: Sequence[RefLike] | None = None,
    result_path: str | os.PathLike | None = None,
    progress: bool | None = None,
    observers: Sequence[Observer] = (),
) -> np.ndarray:
    """Run ``system`` from ``start`` to ``stop`` and return the recorded result.

    Parameters
    ----------
    system : System
    stop : float
    start, step : float, optional
        t0 and the communication step h.
    algorithm : {"ordered", "jacobi"} or Algorithm, optional
    variables : sequence of str, optional
        Columns to record (default: all outputs).
    result_path : path-like, optional
        Result file (CSV, or Parquet for a ``.parquet`` path), streamed during the run; a run
        that fails leaves its rows in ``NAME.partial.csv``.
    progress : bool, optional
        Progress bar (default: when stdout is a terminal).
    observers : sequence of Observer, optional
        Further observers.

    Returns
    -------
    numpy structured array
        ``time`` then ``instance.variable`` fields, one row per communication point.
    """
    recorder = TimeSeriesRecorder(variables, path=result_path)
    with Execution(system, start, step, algorithm,
                   [recorder, ProgressObserver(enabled=progress), *observers], stop=stop) as execution:
        execution.run(stop)
    return recorder.result()
