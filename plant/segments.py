"""Where a plant step is split: every discontinuity of the right-hand side inside it.

Over a step [t, t + h] the inputs are held, but the noise torque jumps at every interval
boundary j P and the load mass at ``load_mass_change_time``; each piece between two of those is
smooth and is integrated on its own (docs/model.md).
"""
from __future__ import annotations

from .noise import INDEX_TOLERANCE, NoiseTorque

#: Relative slack on the load-mass change time against the ends of a step.
CHANGE_TIME_TOLERANCE = 1e-9


def step_segments(t: float, h: float, noise: NoiseTorque, change_time: float) -> list[tuple[float, float]]:
    """The pieces ``[(t, b1), (b1, b2), ..., (bn, t + h)]`` of the step from ``t`` to ``t + h``.

    Boundaries within a tiny tolerance of either end are ignored: they are the rounding of a
    communication point that is meant to be one (a step from 2.999999999 to 3.0 is not split).
    """
    end = t + h
    cuts = []
    if noise.enabled:
        tol = INDEX_TOLERANCE * noise.period
        j = noise.index(t) + 1
        b = noise.boundary(j)
        while b < end - tol:
            if b > t + tol:
                cuts.append(b)
            j += 1
            b = noise.boundary(j)
    tol = CHANGE_TIME_TOLERANCE * max(1.0, abs(t))
    if t + tol < change_time < end - tol:
        cuts.append(change_time)
    cuts.sort()
    edges = [t, *cuts, end]
    return list(zip(edges[:-1], edges[1:]))
