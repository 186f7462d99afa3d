"""Classical RK4 for the plant, with the force solve's warm start passed along explicitly.

The right-hand side of the arms solves the implicit interaction-force equation by Newton's
method (:func:`plant.dynamics.accelerations`); started from the previous evaluation's solution it
converges in fewer iterations. That start is an argument and a result here, never state kept
on an object, so a step's result depends on its arguments only.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

#: ``derivative(x, tau, mass, guess) -> (dx/dt, solution)``: the state's rate under the torque
#: ``tau`` with the load ``mass`` held, and what it solved for (the next call's guess).
Derivative = Callable[[Sequence[float], Sequence[float], float, object], tuple[Sequence[float], object]]


def rk4(derivative: Derivative, x: Sequence[float], a: float, b: float, max_substep: float,
        tau: Sequence[float], mass: float, guess=None) -> tuple[tuple[float, ...], object]:
    """Integrate over [a, b] in equal substeps no longer than ``max_substep``, ``tau`` and ``mass``
    held (a piece of a plant step).

    Returns
    -------
    (x_b, guess)
        The state at ``b`` and the last evaluation's solution (the warm start of the next one).
    """
    span = b - a
    n = max(1, math.ceil(span / max_substep - 1e-9))
    dt = span / n
    half, sixth = 0.5 * dt, dt / 6.0
    x = tuple(x)
    for _ in range(n):
        k1, guess = derivative(x, tau, mass, guess)
        k2, guess = derivative([xi + half * ki for xi, ki in zip(x, k1)], tau, mass, guess)
        k3, guess = derivative([xi + half * ki for xi, ki in zip(x, k2)], tau, mass, guess)
        k4, guess = derivative([xi + dt * ki for xi, ki in zip(x, k3)], tau, mass, guess)
        x = tuple([xi + sixth * (p + 2.0 * (q + r) + s) for xi, p, q, r, s in zip(x, k1, k2, k3, k4)])
    return x, guess
