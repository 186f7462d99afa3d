"""Monte Carlo draws: the distributions a factor may be drawn from, and each sample's values.

Sample k draws from its own stream, ``numpy.random.SeedSequence(seed).spawn(samples)[k]``: the
same whatever the number of samples, so a study extended from 50 to 100 samples with
``--resume`` keeps its first 50. In a sample the factors are drawn in their order, then the
noise seed if the study draws it.
"""
from __future__ import annotations

import dataclasses
import math
import sys
from typing import Sequence

import numpy as np

from ..settings import parse_setting

__all__ = ["NOISE_SEED", "DISTRIBUTIONS", "Distribution", "check_key", "draw_samples"]

NOISE_SEED = "plant.noise_seed"
#: The distributions a factor may be drawn from, with their parameters.
DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high"), "lognormal": ("median", "sigma")}
#: How far from its centre, in its standard deviations, a draw must still be a finite number.
_SPREAD = 10.0
_SEED_RANGE = (1, 2 ** 31 - 1)  # the plant's noise_seed is an FMI Integer (32 bits)


def check_key(key: str, what: str) -> str:
    """A factor's key, ``instance.variable`` (``plant.m[1]``), or ValueError prefixed by ``what``."""
    try:
        return parse_setting(f"{key}=0").key
    except ValueError:
        raise ValueError(f"{what}: {key!r} is no INSTANCE.VARIABLE (e.g. plant.mu or plant.m[1])") from None


@dataclasses.dataclass(frozen=True)
class Distribution:
    """A drawn factor: ``key`` ~ ``kind`` with its two parameters (:data:`DISTRIBUTIONS`):
    normal(mean, std), uniform(low, high), lognormal(median, sigma), the last
    ``median * exp(sigma * N(0, 1))`` (a positive parameter with a relative spread)."""

    key: str
    kind: str
    a: float
    b: float

    def __post_init__(self):
        what = f"distribution of {self.key}"
        check_key(self.key, what)
        if self.kind not in DISTRIBUTIONS:
            raise ValueError(f"{what}: unknown distribution {self.kind!r} (one of {', '.join(DISTRIBUTIONS)})")
        names = DISTRIBUTIONS[self.kind]
        for name, v in zip(names, (self.a, self.b)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{what}: {self.kind} {name} = {v!r} is not a finite number")
        if self.kind == "uniform" and not self.a < self.b:
            raise ValueError(f"{what}: uniform needs low < high, got low = {self.a:g}, high = {self.b:g}")
        if self.kind != "uniform" and not self.b > 0:
            raise ValueError(f"{what}: {self.kind} needs {names[1]} > 0, got {self.b:g}")
        if self.kind == "lognormal" and not self.a > 0:
            raise ValueError(f"{what}: lognormal needs median > 0, got {self.a:g}")
        if not self._draws_are_finite():
            reach = "its range" if self.kind == "uniform" else f"a draw {_SPREAD:g} standard deviations from its centre"
            raise ValueError(f"{what}: {self.kind}({names[0]} {self.a:g}, {names[1]} {self.b:g}) draws values "
                             f"beyond the largest float ({reach} must be a finite number)")

    def _draws_are_finite(self) -> bool:
        """Every draw within :data:`_SPREAD` standard deviations (the uniform's whole range) is finite."""
        if self.kind == "normal":
            return math.isfinite(abs(self.a) + _SPREAD * self.b)
        if self.kind == "uniform":
            return math.isfinite(self.b - self.a)
        return math.log(self.a) + _SPREAD * self.b < math.log(sys.float_info.max)

    def draw(self, rng: np.random.Generator) -> float:
        if self.kind == "normal":
            return float(rng.normal(self.a, self.b))
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        return float(self.a * math.exp(self.b * rng.standard_normal()))

    def describe(self) -> str:
        names = DISTRIBUTIONS[self.kind]
        return f"{self.key} ~ {self.kind}({names[0]} {self.a:g}, {names[1]} {self.b:g})"


def draw_samples(draws: Sequence[Distribution], samples: int, seed: int,
                 noise_seed: bool) -> list[list[tuple[str, float | int]]]:
    """The (key, value) pairs of each of ``samples`` samples: ``draws`` in order, then
    ``plant.noise_seed`` (an integer in [1, 2^31 - 1]) if ``noise_seed``."""
    values = []
    for child in np.random.SeedSequence(seed).spawn(samples):
        rng = np.random.default_rng(child)
        sample: list[tuple[str, float | int]] = [(d.key, d.draw(rng)) for d in draws]
        if noise_seed:
            sample.append((NOISE_SEED, int(rng.integers(*_SEED_RANGE))))
        values.append(sample)
    return values
