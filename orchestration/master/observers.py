"""Observers: they watch an execution and never change it (libcosim's ``observer``).

An observer says which variables it needs (:meth:`Observer.variables`, asked once when the
execution is built, so they are read with the connected outputs in the same batched FMI calls),
and is then told of every communication point, t0 included. It reads values through the
:class:`~orchestration.master.exchange.Signals` it is handed at initialization
(``value(ref)`` or a fast ``reader(refs)``), never through the execution.

Provided: :class:`~orchestration.master.recorders.TimeSeriesRecorder` (its own module),
:class:`ProgressObserver`, a progress bar shown only on a terminal, and :class:`ProgressLog`,
a log line every few seconds (for runs whose output goes to a file or a pipe).
"""

from __future__ import annotations

import logging
import math
import sys
import time as _time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, TextIO

from .errors import SystemDescriptionError
from .refs import VariableRef

if TYPE_CHECKING:  # pragma: no cover
    from .exchange import Signals
    from .system import System

#: The end-of-run failures of observers are the execution's to report.
logger = logging.getLogger(__name__.rpartition(".")[0] + ".execution")

__all__ = ["Observer", "RunInfo", "ProgressObserver", "ProgressLog", "needs_every_point", "observed_variables",
           "tell_finished"]


@dataclass(frozen=True)
class RunInfo:
    """What a run will do: advance from ``first_time`` to ``stop_time``; with a fixed step
    through the communication points t = start + k * step_size, k from first_step to stop_step
    (``stop_step`` is None when the step is error-controlled, ``step_size`` then the first step)."""

    start: float
    step_size: float
    first_step: int
    stop_step: int | None
    first_time: float
    stop_time: float

    def fraction(self, time: float) -> float:
        """The share of the run done at ``time``, in [0, 1]."""
        span = self.stop_time - self.first_time
        return min(max((time - self.first_time) / span, 0.0), 1.0) if span > 0 else 1.0


class Observer:
    """Base class of observers; every hook is a no-op, override the ones you need.

    Hooks are called in this order: :meth:`variables` (once, when the execution is built),
    :meth:`simulation_initialized` (after initialization), then for each ``run``:
    :meth:`run_started`, :meth:`communication_point` at every communication point (also at
    t0, with ``step == 0``, right after initialization), and :meth:`run_finished` (always,
    with the exception if the run failed).

    An observer that overrides :meth:`communication_point` is told of every communication point,
    and the run then steps in Python; one that sets :attr:`every_step` to False is told at
    checkpoints only, which lets the compiled loop (:mod:`~orchestration.master.compiled`) run
    the steps in between.
    """

    #: Whether :meth:`communication_point` must be called at every communication point. False:
    #: at checkpoints only, at least every few milliseconds of wall time and at the last point
    #: of every run (its ``step`` and ``time`` are then those of the point reached).
    every_step: bool = True

    def variables(self, system: "System") -> Iterable[VariableRef]:
        """Variables this observer reads; they are read at every communication point."""
        return ()

    def simulation_initialized(self, values: "Signals") -> None:
        """The FMUs are initialized; ``values`` holds the live values of the variables read."""

    def run_started(self, run: RunInfo) -> None:
        """A run will advance through the communication points of ``run``."""

    def communication_point(self, step: int, time: float) -> None:
        """Values at t_step = t0 + step*h are exchanged and readable."""

    def run_finished(self, step: int, time: float, error: BaseException | None) -> None:
        """The run ended at communication point ``step`` (time ``time``), normally
        (``error is None``) or with ``error``; the FMUs are still loaded."""


def needs_every_point(observer: Observer) -> bool:
    """Whether ``observer`` must be told of every communication point: it overrides
    :meth:`Observer.communication_point` and keeps :attr:`Observer.every_step`."""
    return observer.every_step and type(observer).communication_point is not Observer.communication_point


def observed_variables(observers: Iterable[Observer], system: "System") -> list[VariableRef]:
    """Every variable the observers read, checked: SystemDescriptionError for an unknown one or
    one the master cannot read (an FMI 3.0 array or clock)."""
    observed: list[VariableRef] = []
    for observer in observers:
        for ref in observer.variables(system):
            ref = VariableRef.parse(ref)
            system.variable(ref)  # SystemDescriptionError if unknown
            why = system.component(ref.instance).unsupported(ref.name)
            if why is not None:
                raise SystemDescriptionError(f"{observer!r} cannot read {ref}: it is {why}")
            observed.append(ref)
    return observed


def tell_finished(observers: Iterable[Observer], step: int, time: float,
                  error: BaseException | None) -> Exception | None:
    """Tell every observer the run finished (each one, whatever the others raise); the first
    observer's failure of a run that had none, to raise (every failure is logged)."""
    failure = None
    for observer in observers:
        try:
            observer.run_finished(step, time, error)
        except Exception as exc:
            if error is None and failure is None:
                failure = exc
            logger.exception("observer %r failed at the end of the run", observer)
    return failure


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

    It is told at checkpoints (:attr:`Observer.every_step` is False): at least every few
    milliseconds, far more often than it redraws.
    """

    every_step = False

    def __init__(self, stream: TextIO | None = None, enabled: bool | None = None, updates: int = 100,
                 width: int = 30):
        self.stream = stream
        self.enabled = enabled
        self.updates = max(int(updates), 1)
        self.width = width
        self._active = False
        self._next = math.inf

    def _stream(self) -> TextIO:
        return self.stream if self.stream is not None else sys.stdout

    def _is_enabled(self) -> bool:
        if self.enabled is not None:
            return self.enabled
        isatty = getattr(self._stream(), "isatty", None)
        return bool(isatty and isatty())

    def run_started(self, run: RunInfo) -> None:
        self._active = self._is_enabled()
        self._run = run
        self._every = (run.stop_time - run.first_time) / self.updates
        self._next = run.first_time + self._every if self._active else math.inf
        self._wall = _time.perf_counter()

    def communication_point(self, step: int, time: float) -> None:
        if time >= self._next:
            self._draw(step, time)
            self._next = time + self._every

    def _draw(self, step: int, time: float) -> None:
        run = self._run
        fraction = run.fraction(time)
        filled = int(round(fraction * self.width))
        wall = _time.perf_counter() - self._wall
        simulated = time - run.first_time
        speed = f"  {simulated / wall:5.2f}x real time" if wall > 0 else ""
        bar = "#" * filled + "." * (self.width - filled)
        stream = self._stream()
        stream.write(f"\r[{bar}] {100 * fraction:5.1f}%  t = {time:.4g} s{speed}")
        stream.flush()

    def run_finished(self, step: int, time: float, error: BaseException | None) -> None:
        if self._active:
            self._draw(step, time)
            stream = self._stream()
            stream.write("\n")
            stream.flush()
        self._active = False
        self._next = math.inf


class ProgressLog(Observer):
    """An INFO log line (logger ``orchestration.master.progress``) every ``interval`` seconds of
    wall time: the simulated time, the share of the run done and the real-time factor.

    Parameters
    ----------
    interval : float, optional
        Seconds between two lines (default 5); none for a run that ends sooner.

    It is told at checkpoints (:attr:`Observer.every_step` is False), every few milliseconds.
    """

    every_step = False

    logger = logging.getLogger(__name__.rpartition(".")[0] + ".progress")

    def __init__(self, interval: float = 5.0):
        self.interval = float(interval)
        self._clock = _time.perf_counter
        self._due = math.inf

    def run_started(self, run: RunInfo) -> None:
        self._run = run
        self._started = self._clock()
        self._due = self._started + self.interval

    def communication_point(self, step: int, time: float) -> None:
        now = self._clock()
        if now >= self._due:
            self._due = now + self.interval
            run = self._run
            self.logger.info("t = %.6g s of %.6g s (%.1f %%), %.3gx real time", time, run.stop_time,
                             100 * run.fraction(time), (time - run.first_time) / (now - self._started))

    def run_finished(self, step: int, time: float, error: BaseException | None) -> None:
        self._due = math.inf
