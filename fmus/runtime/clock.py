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
        time, t_base, step, k = self
        if h == step:
            return _new(Clock, (t_base + (k + 1) * h, t_base, h, k + 1))   # tuple.__new__: the hot path
        return _new(Clock, (time + h, time, h, 1))


_new = tuple.__new__
