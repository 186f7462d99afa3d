"""The joint noise torque T_d(t) (docs/model.md, [choice] of Fig. 5b).

Each joint gets an independent normal torque with mean 0 and standard deviation ``std``, held
constant over intervals of ``period`` seconds. The value on ``[j P, (j+1) P)`` is row ``j``:
``std`` times four standard normals made from the block of Philox4x64-10 (Salmon et al., "Parallel
random numbers: as easy as 1, 2, 3", 2011) with the key (seed, 0) and the counter (j, 0, 0, 0), by
Box-Muller. The logarithm, sine and cosine of Box-Muller are polynomials of this module, evaluated
with + - * / and sqrt only (correctly rounded in IEEE arithmetic everywhere), in the same order as
the C twin (``noise.c``): Python, the C of the FMUs and every platform give the same bits, and any
row is computed on its own (random access), so no row is handed from one runtime to the other.

The rows are a pure function of (seed, std, j); :class:`NoiseTorque` computes them a chunk at a
time (numpy, vectorised) and keeps the last few chunks: a memo, not state.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from .layout import Header, array

__all__ = ["INDEX_TOLERANCE", "LARGEST_NORMAL", "NoiseTorque", "philox", "normals", "rows", "HEADER"]

#: Relative tolerance (in periods) when mapping a time to an interval index:
#: a communication point k h is not always an exact multiple of P in floating point.
INDEX_TOLERANCE = 1e-7

#: Philox4x64's multipliers and its key increments (the golden ratio and sqrt(3) - 1 in 64 bits).
PHILOX_M = (0xD2E7470EE14C6C93, 0xCA5A826395121157)
PHILOX_W = (0x9E3779B97F4A7C15, 0xBB67AE8584CAA73B)
ROUNDS = 10


def _series(start: int, count: int) -> tuple[float, ...]:
    """Taylor coefficients (-1)^k / (start + 2 k)!, each rounded once."""
    return tuple(float(Fraction((-1) ** k, math.factorial(start + 2 * k))) for k in range(count))


#: sin(x) = x (S0 + S1 x^2 + ...) and cos(x) = C0 + C1 x^2 + ... on [0, pi/4]: the Taylor series to
#: x^17 and x^18, whose remainders are below 1e-19 there.
SIN = _series(1, 9)
COS = _series(0, 10)
#: ln(f) = s (L0 + L1 s^2 + ...) with s = (f - 1) / (f + 1), f in [sqrt(1/2), sqrt(2)], |s| <= 0.1716:
#: 2 atanh(s) to s^21, remainder below 1e-18 relative.
LOG = tuple(float(Fraction(2, 2 * k + 1)) for k in range(11))
#: ln 2 as a high part with 32 significant bits (e * LN2_HI is exact for |e| < 2^21) and the rest.
LN2_HI = float.fromhex("0x1.62e42feep-1")
LN2_LO = float(Fraction("0.693147180559945309417232121458176568075500134360255254120680009")
               - Fraction(LN2_HI))
SQRT2 = math.sqrt(2.0)
PI_2 = math.pi / 2.0

_M64 = (1 << 64) - 1
#: The largest magnitude a normal of :func:`normals` takes, sqrt(-2 ln 2^-53) (u = 2^-53, the
#: smallest): a noise torque is at most this many times its standard deviation.
LARGEST_NORMAL = math.sqrt(-2.0 * math.log(2.0 ** -53))
_U32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_CHUNK = 256           # rows a chunk (a power of two: a chunk never straddles a counter carry)
_KEPT = 8              # chunks kept


def _mulhilo(a: np.ndarray, b: int) -> tuple[np.ndarray, np.ndarray]:
    """(high, low) 64-bit words of a * b, from 32-bit halves (as noise.c computes them)."""
    b_lo, b_hi = np.uint64(b & 0xFFFFFFFF), np.uint64(b >> 32)
    a_lo, a_hi = a & _U32, a >> _S32
    ll, hl, lh, hh = a_lo * b_lo, a_hi * b_lo, a_lo * b_hi, a_hi * b_hi
    cross = (ll >> _S32) + (hl & _U32) + lh
    return hh + (hl >> _S32) + (cross >> _S32), (cross << _S32) | (ll & _U32)


def philox(counters: np.ndarray, key: tuple[int, int]) -> np.ndarray:
    """Philox4x64-10 of the counters ``counters`` (shape (n, 4), uint64 words, least significant
    first) under ``key`` (two words): the (n, 4) blocks."""
    c = [np.ascontiguousarray(counters[:, i], dtype=np.uint64) for i in range(4)]
    k0, k1 = key
    for r in range(ROUNDS):
        if r:
            k0, k1 = (k0 + PHILOX_W[0]) & _M64, (k1 + PHILOX_W[1]) & _M64
        hi0, lo0 = _mulhilo(c[0], PHILOX_M[0])
        hi1, lo1 = _mulhilo(c[2], PHILOX_M[1])
        c = [hi1 ^ c[1] ^ np.uint64(k0), lo1, hi0 ^ c[3] ^ np.uint64(k1), lo0]
    return np.stack(c, axis=1)


def _horner(coefficients: tuple[float, ...], z: np.ndarray) -> np.ndarray:
    p = np.full_like(z, coefficients[-1])
    for c in reversed(coefficients[:-1]):
        p = c + z * p
    return p


def _log(u: np.ndarray) -> np.ndarray:
    """ln(u) for u in (0, 1]: u = 2^e f, f in [sqrt(1/2), sqrt(2)]; e ln 2 + ln f."""
    m, e = np.frexp(u)                        # exact: u = m 2^e, m in [1/2, 1)
    f, e = m * 2.0, e - 1
    big = f > SQRT2
    f, e = np.where(big, f * 0.5, f), np.where(big, e + 1, e).astype(np.float64)
    s = (f - 1.0) / (f + 1.0)
    return e * LN2_HI + (s * _horner(LOG, s * s) + e * LN2_LO)


def _sin_cos_turn(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sin and cos of 2 pi a / 2^53 for integers a in [0, 2^53): the quadrant from a's top two
    bits, the rest reduced to [0, pi/4] exactly (in units of the quadrant) before it is scaled."""
    quadrant = a >> np.uint64(51)
    rest = a & np.uint64((1 << 51) - 1)
    upper = rest > np.uint64(1 << 50)
    x = np.where(upper, np.uint64(1 << 51) - rest, rest).astype(np.float64) * 2.0 ** -51 * PI_2
    z = x * x
    s, c = x * _horner(SIN, z), _horner(COS, z)
    s, c = np.where(upper, c, s), np.where(upper, s, c)           # the angle from the quadrant's end
    sin = np.choose(quadrant.astype(np.intp), [s, c, -s, -c])
    cos = np.choose(quadrant.astype(np.intp), [c, -s, -c, s])
    return sin, cos


def normals(blocks: np.ndarray) -> np.ndarray:
    """Four standard normals from each Philox block (Box-Muller on the word pairs (0, 1), (2, 3)):
    u = ((w0 >> 11) + 1) 2^-53 in (0, 1], r = sqrt(-2 ln u), (r cos 2 pi v, r sin 2 pi v) with
    v = (w1 >> 11) 2^-53."""
    out = np.empty(blocks.shape, dtype=np.float64)
    shift = np.uint64(11)
    for pair in (0, 2):
        u = ((blocks[:, pair] >> shift) + np.uint64(1)).astype(np.float64) * 2.0 ** -53
        r = np.sqrt(-2.0 * _log(u))
        sin, cos = _sin_cos_turn(blocks[:, pair + 1] >> shift)
        out[:, pair], out[:, pair + 1] = r * cos, r * sin
    return out


def rows(seed: int, std: float, first: int, count: int) -> np.ndarray:
    """Rows ``first`` .. ``first + count - 1`` of the noise of ``seed`` and ``std``: (count, 4).
    The counter is j as four 64-bit words, least significant first (j beyond 2^256 wraps)."""
    low = first & _M64
    if low + count <= 1 << 64:   # no carry out of the first word: the others are first's
        counters = np.empty((count, 4), dtype=np.uint64)
        counters[:, 0] = np.arange(count, dtype=np.uint64) + np.uint64(low)
        counters[:, 1:] = [(first >> shift) & _M64 for shift in (64, 128, 192)]
    else:
        counters = np.array([[(j >> shift) & _M64 for shift in (0, 64, 128, 192)]
                             for j in range(first, first + count)], dtype=np.uint64).reshape(count, 4)
    return normals(philox(counters, (seed & _M64, (seed >> 64) & _M64))) * std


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
        self._chunks: dict[int, list[tuple[float, float, float, float]]] = {}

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
            return (0.0, 0.0, 0.0, 0.0)
        if j < 0:
            raise ValueError(f"noise interval index must be non-negative, got {j} (time before 0?)")
        chunk = self._chunks.get(j // _CHUNK)
        if chunk is None:
            if len(self._chunks) >= _KEPT:
                del self._chunks[next(iter(self._chunks))]   # the oldest
            chunk = self._chunks[j // _CHUNK] = list(map(tuple, rows(self.seed, self.std, j - j % _CHUNK,
                                                                      _CHUNK).tolist()))
        return chunk[j % _CHUNK]

    def at(self, t: float) -> tuple[float, float, float, float]:
        """T_d(t) [N m], right-continuous at interval boundaries."""
        return self.row(self.index(t)) if self.enabled else (0.0, 0.0, 0.0, 0.0)

    def on_piece(self, a: float, b: float) -> tuple[float, float, float, float]:
        """The torque on a piece [a, b] of a step that lies inside one interval (see
        :func:`plant.segments.step_segments`), taken at its midpoint, away from rounding."""
        return self.row(math.floor(0.5 * (a + b) / self.period)) if self.enabled else (0.0, 0.0, 0.0, 0.0)


def _header_parts() -> list[str]:
    return [array("uint64_t", "NOISE_PHILOX_M", [f"UINT64_C({hex(m)})" for m in PHILOX_M], "Philox4x64's multipliers"),
            array("uint64_t", "NOISE_PHILOX_W", [f"UINT64_C({hex(w)})" for w in PHILOX_W], "its key increments"),
            array("double", "NOISE_SIN", SIN, "sin(x) = x (S0 + S1 x^2 + ...), x in [0, pi/4]"),
            array("double", "NOISE_COS", COS, "cos(x) = C0 + C1 x^2 + ..."),
            array("double", "NOISE_LOG", LOG, "ln(f) = s (L0 + L1 s^2 + ...), s = (f - 1) / (f + 1)"),
            array("double", "NOISE_SCALARS", (LN2_HI, LN2_LO, SQRT2, PI_2), "ln 2 (high, low), sqrt(2), pi/2")]


#: plant/noise_constants.h: the constants of the noise for noise.c.
HEADER = Header("plant/noise_constants.h", "The constants of plant/noise.py for plant/noise.c.", _header_parts)
