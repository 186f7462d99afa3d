"""The joint noise torque T_d(t) (docs/model.md, [choice] of Fig. 5b).

Each joint gets an independent normal torque with mean 0 and standard deviation
``std``, held constant over intervals of ``period`` seconds. The value on
``[j P, (j+1) P)`` is row ``j`` of the ``(.., 4)`` stream that
``numpy.random.default_rng(seed).standard_normal`` draws, scaled by ``std``.
Rows are drawn in chunks and cached; drawing in chunks gives the same rows, so the cache is a
memo of a pure function of (seed, j), not state: any two objects with the same parameters give
the same torque at the same time, whatever was asked of them before.
"""
from __future__ import annotations

import math

import numpy as np

#: Relative tolerance (in periods) when mapping a time to an interval index:
#: a communication point k h is not always an exact multiple of P in floating point.
INDEX_TOLERANCE = 1e-7

_CHUNK_ROWS = 4096
_ZERO = (0.0, 0.0, 0.0, 0.0)


class NoiseTorque:
    """Piecewise-constant normal noise torque on the four joints."""

    def __init__(self, std: float, period: float, seed: int):
        if not (math.isfinite(std) and std >= 0):
            raise ValueError(f"noise_std must be finite and non-negative, got {std!r}")
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"noise_period must be finite and positive, got {period!r}")
        self.std = float(std)
        self.period = float(period)
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        self._rows: list[tuple[float, float, float, float]] = []
        self._table = np.zeros((0, 4))   # the rows as one array, with room to grow (doubling)
        self._drawn = self._table

    @property
    def enabled(self) -> bool:
        return self.std > 0.0

    def index(self, t: float) -> int:
        """Interval index j with j P <= t < (j+1) P, tolerant to rounding of t."""
        return math.floor(t / self.period + INDEX_TOLERANCE)

    def boundary(self, j: int) -> float:
        """Start time j P of interval j."""
        return j * self.period

    def row(self, j: int) -> tuple[float, float, float, float]:
        """The torque on interval j [N m]."""
        if not self.enabled:
            return _ZERO
        if j < 0:
            raise ValueError(f"noise interval index must be non-negative, got {j} (time before 0?)")
        while j >= len(self._rows):
            chunk = self._rng.standard_normal((_CHUNK_ROWS, 4)) * self.std
            n = len(self._rows)
            if n + _CHUNK_ROWS > len(self._table):
                grown = np.zeros((max(2 * len(self._table), _CHUNK_ROWS), 4))
                grown[:n] = self._table[:n]
                self._table = grown
            self._table[n:n + _CHUNK_ROWS] = chunk
            self._rows.extend(map(tuple, chunk.tolist()))
        return self._rows[j]

    def drawn(self) -> np.ndarray:
        """The rows drawn so far as one C-contiguous (n, 4) float64 array (the same numbers; the
        same object until more are drawn)."""
        if len(self._drawn) != len(self._rows):   # (the table only grows with the rows)
            self._drawn = self._table[:len(self._rows)]
        return self._drawn

    def at(self, t: float) -> tuple[float, float, float, float]:
        """T_d(t) [N m], right-continuous at interval boundaries."""
        return self.row(self.index(t)) if self.enabled else _ZERO

    def on_piece(self, a: float, b: float) -> tuple[float, float, float, float]:
        """The torque on a piece [a, b] of a step that lies inside one interval (see
        :func:`plant.segments.step_segments`), taken at its midpoint, away from rounding."""
        return self.row(math.floor(0.5 * (a + b) / self.period)) if self.enabled else _ZERO
