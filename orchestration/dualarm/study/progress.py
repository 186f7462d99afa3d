"""The study's progress: a bar on a terminal, else a log line every few seconds.

The style of the master's :class:`~orchestration.master.ProgressObserver` and
:class:`~orchestration.master.ProgressLog` (what ``dualarm simulate`` shows), counted in runs
instead of simulated time: done and failed counts, runs per minute, the time left.
"""
from __future__ import annotations

import logging
import sys
import time
from typing import TextIO

__all__ = ["StudyProgress", "duration"]

logger = logging.getLogger("dualarm.study")


def duration(seconds: float) -> str:
    """``2 h 05 min``, ``3 min 20 s``, ``12.3 s``."""
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, s = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes} min {s:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class StudyProgress:
    """Counts the finished runs of ``total`` and shows them.

    Parameters
    ----------
    total
        The runs to do.
    stream
        Where the bar is drawn (default ``sys.stdout``).
    bar
        Draw a bar (default: if ``stream`` is a terminal); else log every ``interval`` seconds.
    interval
        Seconds between two log lines (default 5), or two redraws of the bar (0.5 s).
    """

    def __init__(self, total: int, stream: TextIO | None = None, bar: bool | None = None,
                 interval: float | None = None, width: int = 30, clock=time.perf_counter):
        self.total = total
        self.stream = stream if stream is not None else sys.stdout
        isatty = getattr(self.stream, "isatty", None)
        self.bar = bool(isatty and isatty()) if bar is None else bar
        self.interval = interval if interval is not None else (0.5 if self.bar else 5.0)
        self.width = width
        self.clock = clock
        self.done = self.failed = 0
        self.started = clock()
        self._due = self.started + self.interval

    def finished(self, ok: bool) -> None:
        """A run finished (``ok``: with status ok)."""
        self.done += 1
        self.failed += not ok

    @property
    def rate(self) -> float:
        """Runs per minute so far."""
        elapsed = self.clock() - self.started
        return 60 * self.done / elapsed if elapsed > 0 else 0.0

    def text(self) -> str:
        rate = self.rate
        left = ""
        if rate > 0 and self.done < self.total:
            left = f", about {duration(60 * (self.total - self.done) / rate)} left"
        return f"{self.done}/{self.total} runs, {self.failed} failed, {rate:.1f} runs/min{left}"

    def tick(self, force: bool = False) -> None:
        """Show the progress if it is due (or ``force``)."""
        now = self.clock()
        if not force and now < self._due:
            return
        self._due = now + self.interval
        if self.bar:
            filled = int(round(self.width * self.done / self.total)) if self.total else self.width
            self.stream.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {self.text()}\033[K")
            self.stream.flush()
        else:
            logger.info("%s", self.text())

    def close(self) -> None:
        """The last state, and the end of the bar's line."""
        self.tick(force=True)
        if self.bar:
            self.stream.write("\n")
            self.stream.flush()
