"""A first-order lag dx/dt = k (u - x), stepped exactly, with optional white noise."""
from __future__ import annotations

import math

import numpy as np


class StepFailed(RuntimeError):
    """The step could not be computed (|u| beyond the limit): retry from a saved state."""


class Lag:
    """The lag's state and its exact step over [t, t + h] with u held."""

    def __init__(self, k: float, x_start: float, noise_std: float, seed: int, u_max: float):
        if not k > 0.0:
            raise ValueError(f"k must be positive, not {k!r}")
        if not u_max > 0.0:
            raise ValueError(f"u_max must be positive (100% of the steps would fail), not {u_max!r}")
        self.k = k
        self.noise_std = noise_std
        self.u_max = u_max
        self.x = x_start
        self.steps = 0
        self.rng = np.random.default_rng(seed)

    def step(self, u: float, h: float, noisy: bool) -> None:
        if abs(u) > self.u_max:
            raise StepFailed(f"|u| = {abs(u)!r} exceeds u_max = {self.u_max!r}")
        x = u + (self.x - u) * math.exp(-self.k * h)
        if noisy and self.noise_std > 0.0:
            x += self.noise_std * math.sqrt(h) * float(self.rng.standard_normal())
        self.x = x
        self.steps += 1

    def state(self):
        return self.x, self.steps, self.rng.bit_generator.state

    def restore(self, state) -> None:
        self.x, self.steps, self.rng.bit_generator.state = state
