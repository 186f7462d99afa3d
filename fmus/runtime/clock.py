"""An FMU's own time, kept exactly: t = t_base + k h for the k-th step since the step size last
changed to h, so that it equals a master's ``start + k * step`` bit for bit (never accumulated)."""
from __future__ import annotations

from typing import NamedTuple

__all__ = ["Clock"]


class Clock(NamedTuple):
    """The time ``t_base + k * h`` (``k = 0``: the base itself). A value: a step makes a new one."""

    time: float
    t_base: float
    h: float = 0.0
    k: int = 0

    @classmethod
    def start(cls, t0: float) -> "Clock":
        return cls(t0, t0)

    def after(self, h: float) -> "Clock":
        """The clock one step of ``h`` later (a new step size starts a new base)."""
        if h == self.h:
            k = self.k + 1
            return Clock(self.t_base + k * h, self.t_base, h, k)
        return Clock(self.time + h, self.time, h, 1)
