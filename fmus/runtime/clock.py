"""An FMU's own time, kept exactly: t = t_base + k h for the k-th step since the step size last
changed to h, so that it equals a master's ``start + k * step`` bit for bit (never accumulated)."""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Clock"]


@dataclass(frozen=True)
class Clock:
    """The time ``t_base + k * h`` (``k = 0``: the base itself)."""

    t_base: float
    h: float = 0.0
    k: int = 0

    @property
    def time(self) -> float:
        return self.t_base + self.k * self.h

    def after(self, h: float) -> "Clock":
        """The clock one step of ``h`` later (a new step size starts a new base)."""
        if h == self.h:
            return Clock(self.t_base, h, self.k + 1)
        return Clock(self.time, h, 1)
