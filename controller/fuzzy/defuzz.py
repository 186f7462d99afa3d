"""Defuzzification: the exact centroid of a Mamdani aggregate of clipped triangles.

:func:`centroid` is the readable, general form (any triangles, any clip levels); the fuzzy
unit's fast path (:class:`~controller.fuzzy.unit.FuzzyUnit`) computes the same number in closed
form for its own output sets, and the tests hold one against the other.
"""
from __future__ import annotations

import math
from typing import Sequence

from .membership import trimf


class EmptyOutputSetError(ValueError):
    """The aggregated output fuzzy set has zero area, so it has no centroid."""


def _aggregate(y: float, triangles, levels) -> float:
    """Mamdani aggregated grade ``max_k min(w_k, tri_k(y))`` at one point."""
    mu = 0.0
    for (a, b, c), w in zip(triangles, levels):
        if w > 0.0:
            g = min(w, trimf(y, a, b, c))
            if g > mu:
                mu = g
    return mu


def centroid(triangles: Sequence[tuple[float, float, float]],
             clip_levels: Sequence[float]) -> float:
    """Exact centroid of the Mamdani aggregate ``mu(y) = max_k min(w_k, tri_k(y))``.

    Parameters
    ----------
    triangles : sequence of (a, b, c)
        Consequent triangles, each with ``a <= b <= c`` and ``a < c``.
    clip_levels : sequence of float
        Clip level (rule strength) ``w_k`` in [0, 1] of each triangle; 0 switches it off.

    Returns
    -------
    float
        ``integral(y * mu) / integral(mu)``.

    Raises
    ------
    ValueError
        If the lengths differ, a triangle is malformed or a level is outside [0, 1].
    EmptyOutputSetError
        If the aggregated set has zero area (for instance all levels are 0).

    Notes
    -----
    ``mu`` is piecewise linear. Its breakpoints are among: the triangle vertices, the points
    where a triangle edge crosses a clip level (its own or another triangle's) and the points
    where two edges cross. Between consecutive breakpoints ``mu`` is linear, so with the
    midpoint ``m`` and width ``h`` of the piece, ``integral(mu) = h mu(m)`` and
    ``integral(y mu) = h m mu(m) + slope h**3 / 12`` exactly. ``mu`` is sampled strictly inside
    each piece (at its quarter points), so jumps at shoulder triangles (``a == b``) are handled.
    No grid is involved: the result is exact up to rounding.
    """
    tris = [tuple(float(v) for v in t) for t in triangles]
    levels = [float(w) for w in clip_levels]
    if len(tris) != len(levels):
        raise ValueError(f"triangles and clip_levels must have the same length, got "
                         f"{len(tris)} and {len(levels)}")
    for t in tris:
        if len(t) != 3 or not all(math.isfinite(v) for v in t) or not (t[0] <= t[1] <= t[2]) \
                or not t[0] < t[2]:
            raise ValueError(f"triangles must be finite (a, b, c) with a <= b <= c and a < c, "
                             f"got {t!r}")
    for w in levels:
        if not 0.0 <= w <= 1.0:  # also rejects NaN
            raise ValueError(f"clip_levels must lie in [0, 1], got {w!r}")

    active = [(t, w) for t, w in zip(tris, levels) if w > 0.0]
    if not active:
        raise EmptyOutputSetError("aggregated output set is empty: all clip levels are 0")

    # Edges as (x0, y0, x1, y1) line segments with x0 < x1.
    edges = []
    points = set()
    for (a, b, c), _ in active:
        points.update((a, b, c))
        if b > a:
            edges.append((a, 0.0, b, 1.0))
        if c > b:
            edges.append((b, 1.0, c, 0.0))
    clip = [w for _, w in active if w < 1.0]
    for x0, y0, x1, y1 in edges:
        for w in clip:  # where this edge crosses a clip level
            points.add(x0 + (w - y0) * (x1 - x0) / (y1 - y0))
    for i, (p0, q0, p1, q1) in enumerate(edges):  # where two edges cross
        s1 = (q1 - q0) / (p1 - p0)
        for r0, t0, r1, t1 in edges[i + 1:]:
            s2 = (t1 - t0) / (r1 - r0)
            if s1 != s2:
                # q0 + s1 (x - p0) = t0 + s2 (x - r0)
                x = (t0 - q0 + s1 * p0 - s2 * r0) / (s1 - s2)
                if max(p0, r0) < x < min(p1, r1):
                    points.add(x)

    lo = min(t[0] for t, _ in active)
    hi = max(t[2] for t, _ in active)
    xs = sorted(x for x in points if lo <= x <= hi)

    area = 0.0
    moment = 0.0
    for x0, x1 in zip(xs, xs[1:]):
        h = x1 - x0
        if h <= 0.0:
            continue
        mu_q1 = _aggregate(x0 + 0.25 * h, tris, levels)
        mu_q3 = _aggregate(x0 + 0.75 * h, tris, levels)
        mu_mid = 0.5 * (mu_q1 + mu_q3)
        slope = (mu_q3 - mu_q1) / (0.5 * h)
        mid = 0.5 * (x0 + x1)
        area += h * mu_mid
        moment += h * mid * mu_mid + slope * h ** 3 / 12.0
    if not area > 0.0:
        raise EmptyOutputSetError(f"aggregated output set has zero area (area = {area!r})")
    return moment / area
