"""Where the time of a run goes: seconds inside each instance's FMI calls against the master's own.

An :class:`~orchestration.master.execution.Execution` created with ``timing=True`` wraps every
FMI call of the run loop in :func:`timed`, accumulating into the instance's :class:`Timer`, and
reports a :class:`TimingReport`. The wrapper's own cost (:func:`cost_per_call`, measured once
per process) is reported on its own line, not as the master's: with FMU calls of a microsecond
or two it would otherwise double the master's share.
"""

from __future__ import annotations

import functools
import math
import time as _time
from dataclasses import dataclass, field
from typing import Callable

__all__ = ["TimingReport", "Timer", "timed", "cost_per_call"]


@dataclass
class TimingReport:
    """Where the time of the runs went (``Execution(..., timing=True)``).

    Attributes
    ----------
    steps : int
        Communication steps done by ``run``.
    wall : float
        Seconds spent in ``run`` (stepping, exchange, observers).
    fmu : dict
        Instance -> seconds inside its FMI calls (doStep, get, set; fmpy's thin call layer
        included).
    calls : dict
        Instance -> number of FMI calls timed.
    loops : dict
        Each algebraic loop -> (solves, mean and most iterations per solve).
    instrumentation : float
        Seconds the timing itself cost (the calls timed times :func:`cost_per_call`).
    """

    steps: int
    wall: float
    fmu: dict[str, float]
    calls: dict[str, int]
    loops: dict[str, tuple[int, float, int]] = field(default_factory=dict)
    instrumentation: float = 0.0

    @property
    def master(self) -> float:
        """Seconds the master spent outside FMU calls (exchange bookkeeping, observers), the
        timing's own cost taken out."""
        return self.wall - sum(self.fmu.values()) - self.instrumentation

    def per_step_us(self, seconds: float) -> float:
        return 1e6 * seconds / self.steps if self.steps else math.nan

    def __str__(self) -> str:
        lines = [f"{'':20s} {'seconds':>10s} {'share':>7s} {'us/step':>10s} {'calls/step':>11s}"]
        wall = self.wall or math.nan
        for name, seconds in self.fmu.items():
            calls = self.calls[name] / self.steps if self.steps else math.nan
            lines.append(
                f"{name:20s} {seconds:10.4f} {100 * seconds / wall:6.1f}% "
                f"{self.per_step_us(seconds):10.2f} {calls:11.1f}"
            )
        for name, seconds in (("master (own time)", self.master), ("timing (its own cost)", self.instrumentation)):
            lines.append(f"{name:20s} {seconds:10.4f} {100 * seconds / wall:6.1f}% {self.per_step_us(seconds):10.2f}")
        lines.append(f"{'total':20s} {self.wall:10.4f} {100.0:6.1f}% {self.per_step_us(self.wall):10.2f}")
        for name, (solves, mean, most) in self.loops.items():
            lines.append(f"algebraic loop {name}: {solves} solves, iterations {mean:.2f} on average, {most} at most")
        return "\n".join(lines)


class Timer:
    """Accumulates seconds and calls spent in an instance's FMI calls."""

    __slots__ = ("seconds", "calls")

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.seconds = 0.0
        self.calls = 0


def timed(function: Callable, timer: Timer) -> Callable:
    """``function``, timed into ``timer``."""
    clock = _time.perf_counter

    def call(*args):
        start = clock()
        try:
            return function(*args)
        finally:
            timer.seconds += clock() - start
            timer.calls += 1

    return call


def _nothing(*args) -> None:
    return None


@functools.cache
def cost_per_call(calls: int = 20000) -> float:
    """Seconds that :func:`timed` adds to a call outside the interval it measures (the part it
    would otherwise leave to the master's own time; the part inside, about one clock read, stays
    in the FMU's), measured once per process: the best of 5 rounds of ``calls`` timed calls of a
    function that does nothing, less their measured intervals and the loop's own cost."""
    clock = _time.perf_counter
    best = math.inf
    for _ in range(5):
        timer = Timer()
        wrapped = timed(_nothing, timer)
        start = clock()
        for _ in range(calls):
            wrapped()
        middle = clock()
        for _ in range(calls):
            pass
        loop = clock() - middle
        best = min(best, (middle - start - timer.seconds - loop) / calls)
    return max(0.0, best)
