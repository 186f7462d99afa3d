"""Membership functions of the fuzzy unit, pure functions of a point (docs/model.md).

Inputs: five triangles NB, NS, Z, PS, PB on the normalised universe [-1, 1], peaking at -1,
-0.5, 0, 0.5, 1 with half-width 0.5 (neighbours overlap at 0.5). Outputs: five triangles VS, S,
M, B, VB peaking at their centres, feet at the neighbouring centres ([choice], Fig. 4b is not in
the text).
"""
from __future__ import annotations

import math
from typing import Sequence

from .rules import OUTPUT_TERMS

#: Peaks of the input triangles NB..PB on the normalised universe [-1, 1].
INPUT_PEAKS: tuple[float, ...] = (-1.0, -0.5, 0.0, 0.5, 1.0)
#: Half-width of every input triangle; neighbours overlap at membership 0.5.
INPUT_HALF_WIDTH = 0.5

def sat(x: float) -> float:
    """Saturation: clip ``x`` to the normalised universe [-1, 1].

    Parameters
    ----------
    x : float
        Scaled input, ``SF * e``.

    Returns
    -------
    float
        ``min(max(x, -1), 1)``.
    """
    if x > 1.0:
        return 1.0
    if x < -1.0:
        return -1.0
    return float(x)


def trimf(x: float, a: float, b: float, c: float) -> float:
    """Triangular membership function with feet ``a``, ``c`` and peak ``b``.

    Parameters
    ----------
    x : float
        Point of the universe.
    a, b, c : float
        Left foot, peak and right foot, ``a <= b <= c``. ``a == b`` or ``b == c`` give a
        shoulder (the grade jumps to 1 at ``b``), as in ``skfuzzy.trimf``.

    Returns
    -------
    float
        Grade of membership in [0, 1].

    Raises
    ------
    ValueError
        If not ``a <= b <= c``.
    """
    if not (a <= b <= c):
        raise ValueError(f"trimf requires a <= b <= c, got (a, b, c) = ({a!r}, {b!r}, {c!r})")
    if x == b:
        return 1.0
    if a < x < b:
        return (x - a) / (b - a)
    if b < x < c:
        return (c - x) / (c - b)
    return 0.0


_INPUT_TRIANGLES: tuple[tuple[float, float, float], ...] = tuple(
    (p - INPUT_HALF_WIDTH, p, p + INPUT_HALF_WIDTH) for p in INPUT_PEAKS
)


def input_memberships(x: float) -> tuple[float, float, float, float, float]:
    """Grades of a normalised input in NB, NS, Z, PS, PB.

    Parameters
    ----------
    x : float
        Normalised input; it is saturated to [-1, 1] first (so ``NB(-1) = PB(1) = 1`` and
        every input outside the universe is graded like its end point).

    Returns
    -------
    tuple of 5 float
        Grades in the order of :data:`INPUT_TERMS`. At most two adjacent grades are non-zero
        and they sum to 1.

    Raises
    ------
    ValueError
        If ``x`` is NaN.
    """
    if math.isnan(x):
        raise ValueError(f"x must not be NaN, got {x!r}")
    xs = sat(x)
    return tuple(trimf(xs, a, b, c) for a, b, c in _INPUT_TRIANGLES)  # type: ignore[return-value]


def validate_centers(name: str, centers: Sequence[float]) -> tuple[float, ...]:
    """Return ``centers`` as a tuple of 5 finite, strictly increasing floats or raise."""
    try:
        values = tuple(float(c) for c in centers)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of 5 numbers, got {centers!r}") from None
    if len(values) != len(OUTPUT_TERMS):
        raise ValueError(f"{name} must have {len(OUTPUT_TERMS)} centres, got {len(values)}: "
                         f"{centers!r}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name} must be finite, got {centers!r}")
    if not all(lo < hi for lo, hi in zip(values, values[1:])):
        raise ValueError(f"{name} must be strictly increasing, got {centers!r}")
    return values


def output_membership_functions(
        centers: Sequence[float]) -> tuple[tuple[float, float, float], ...]:
    """Triangles VS, S, M, B, VB of an output variable (docs/model.md, the [choice]).

    Each triangle peaks at its centre and has its feet at the neighbouring centres; the outer
    feet are mirrored, ``c1 - (c2 - c1)`` and ``c5 + (c5 - c4)``.

    Parameters
    ----------
    centers : sequence of 5 float
        Finite, strictly increasing centres ``c1..c5``.

    Returns
    -------
    tuple of 5 (a, b, c)
        Feet and peak of each triangle, in the order of :data:`OUTPUT_TERMS`.

    Raises
    ------
    ValueError
        If ``centers`` is not 5 finite, strictly increasing numbers.
    """
    c = validate_centers("centers", centers)
    feet = (c[0] - (c[1] - c[0]),) + c + (c[4] + (c[4] - c[3]),)
    return tuple((feet[k], feet[k + 1], feet[k + 2]) for k in range(len(c)))
