"""A study's design: the factors it varies and the runs they give.

A factor is a parameter of the closed loop's FMUs (``plant.mu``, ``controller.m_nom[1]``), the
keys of ``--set``. A *grid* factor takes each of its values (``--grid plant.mu=0.2:0.6:5``); a
*drawn* factor takes a value drawn from a distribution in each Monte Carlo sample. The runs are
every grid point, times every sample (one, without Monte Carlo), times every controller; the
sample's draws are the same at every grid point and for both controllers (common random
numbers: the controllers meet the same plants and the same noise). Their number,
:attr:`Study.size`, is counted from the factors alone, so that a study of more runs than
``--max-runs`` is refused before a run is made or a sample drawn (:meth:`Study.check_size`;
a range of more values than that alone, before its values are made).

Each sample draws from its own stream, ``SeedSequence(seed).spawn(samples)[k]``, so sample k is
the same whatever the number of samples (:mod:`.draws`). A Monte Carlo study draws
``plant.noise_seed`` per sample too, unless it is set, a grid factor or drawn otherwise.

A run is keyed by what defines its result: the controller, the factor values (the noise seed
included), the stop time, the step, the fixed settings and the time the errors are measured from
(:attr:`Run.run_id`, a hash of them).
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from typing import Sequence

import numpy as np

from ..settings import CONTROLLERS, Setting, parse_setting
from .draws import DISTRIBUTIONS, NOISE_SEED, Distribution, check_key, draw_samples

__all__ = ["MAX_RUNS", "Grid", "Study", "Run", "parse_grid", "grid_values", "controllers_of"]

#: The default of --max-runs: a study of more runs than this is refused before any is made.
MAX_RUNS = 10 ** 6


def _number(text: str, what: str) -> float | int:
    text = text.strip()
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{what}: {text!r} is not a finite number")
    return value


def grid_values(start: float, stop: float, count: int, what: str, max_runs: int = MAX_RUNS) -> tuple[float, ...]:
    """``count`` evenly spaced values from ``start`` to ``stop`` (both included), rounded to 12
    significant digits so that 0.2:0.6:5 gives 0.3, not 0.30000000000000004. A count of more
    than ``max_runs`` is refused before any value is made: it alone gives more runs."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"{what}: the count must be a positive integer, got {count!r}")
    if count > max_runs:
        raise ValueError(f"{what}: {count} values give more runs than --max-runs {max_runs} allows")
    if count == 1 and start != stop:
        raise ValueError(f"{what}: one value from {start:g} to {stop:g}? give a count of 2 or more")
    return tuple(float(f"{v:.12g}") for v in np.linspace(start, stop, count))


def _check_values(values: Sequence, what: str) -> None:
    if not values:
        raise ValueError(f"{what}: no value")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{what}: {v!r} is not a finite number")
    if len(set(values)) != len(values):
        raise ValueError(f"{what}: a value is given twice in {list(values)}")


@dataclasses.dataclass(frozen=True)
class Grid:
    """A grid factor: the parameter ``key`` takes each of ``values``."""

    key: str
    values: tuple[float | int, ...]

    def __post_init__(self):
        what = f"grid factor {self.key}"
        check_key(self.key, what)
        _check_values(self.values, what)

    def describe(self) -> str:
        return f"{self.key} ({len(self.values)} values, {min(self.values):g} to {max(self.values):g})"


def parse_grid(option: str, max_runs: int = MAX_RUNS) -> Grid:
    """``KEY=V1,V2,...`` or ``KEY=START:STOP:COUNT`` (the ``--grid`` option; a COUNT of more
    than ``max_runs`` is refused, :func:`grid_values`)."""
    key, sep, text = option.partition("=")
    what = f"--grid {option}"
    if not sep or not text.strip():
        raise ValueError(f"{what}: expected KEY=V1,V2,... or KEY=START:STOP:COUNT (e.g. plant.mu=0.2:0.6:5)")
    key = check_key(key.strip(), what)
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ValueError(f"{what}: a range is START:STOP:COUNT, e.g. 0.2:0.6:5")
        start, stop = (float(_number(p, what)) for p in parts[:2])
        count = _number(parts[2], what)
        return Grid(key, grid_values(start, stop, count, what, max_runs))
    values = tuple(_number(part, what) for part in text.split(","))
    _check_values(values, what)
    return Grid(key, values)


def _text(value: float | int) -> str:
    """A value as the text of a setting that reads back exactly."""
    return str(value) if isinstance(value, int) else repr(float(value))


@dataclasses.dataclass(frozen=True)
class Run:
    """One co-simulation of the study: ``controller`` with the factor ``values`` (key, value)."""

    controller: str
    values: tuple[tuple[str, float | int], ...]
    sample: int
    stop: float
    step: float
    settings: tuple[Setting, ...] = ()
    errors_from: float = 0.0   # [s] the metrics of |e| and |u| over t >= errors_from

    @property
    def run_id(self) -> str:
        """16 hex digits of a SHA-256 of everything that defines the run's result."""
        key = {"controller": self.controller, "values": [[k, _text(v)] for k, v in sorted(self.values)],
               "stop": repr(float(self.stop)), "step": repr(float(self.step)),
               "errors_from": repr(float(self.errors_from)),
               "settings": sorted([s.key, s.text] for s in self.settings)}
        return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]

    def all_settings(self) -> list[Setting]:
        """The fixed settings and the factor values: the ``--set`` of a single ``dualarm simulate``."""
        return [*self.settings, *(parse_setting(f"{k}={_text(v)}") for k, v in self.values)]

    def describe(self) -> str:
        return ", ".join(f"{k}={_text(v) if isinstance(v, int) else f'{v:.6g}'}" for k, v in self.values)


@dataclasses.dataclass(frozen=True)
class Study:
    """What a study varies and how each run is made."""

    grid: tuple[Grid, ...] = ()
    draws: tuple[Distribution, ...] = ()
    samples: int = 0      # Monte Carlo samples; 0: none
    seed: int = 0         # of the Monte Carlo draws
    controllers: tuple[str, ...] = CONTROLLERS
    stop: float = 6.0
    step: float = 1e-3
    settings: tuple[Setting, ...] = ()
    errors_from: float = 0.0

    def __post_init__(self):
        keys = [g.key for g in self.grid] + [d.key for d in self.draws] + [s.key for s in self.settings]
        for key in {k for k in keys if keys.count(k) > 1}:
            raise ValueError(f"{key} is given more than once (as a grid factor, a distribution or a --set)")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 0:
            raise ValueError(f"samples must be a non-negative integer, got {self.samples!r}")
        if self.draws and not self.samples:
            raise ValueError("distributions are drawn per Monte Carlo sample: give samples = N too")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        if not 0 <= self.errors_from < self.stop:
            raise ValueError(f"the errors are measured from t = {self.errors_from:g} s: that must be at least 0 and "
                             f"before the stop at {self.stop:g} s")
        bad = [c for c in self.controllers if c not in CONTROLLERS]
        if bad or not self.controllers or len(set(self.controllers)) != len(self.controllers):
            raise ValueError(f"controllers must be some of {', '.join(CONTROLLERS)}, got {list(self.controllers)}")

    @property
    def draws_noise_seed(self) -> bool:
        """Whether each Monte Carlo sample draws its own ``plant.noise_seed``."""
        given = {g.key for g in self.grid} | {d.key for d in self.draws} | {s.key for s in self.settings}
        return self.samples > 0 and NOISE_SEED not in given

    @property
    def factors(self) -> list[str]:
        """The keys that vary, in column order: grid factors, drawn factors, the drawn noise seed."""
        return [g.key for g in self.grid] + [d.key for d in self.draws] + ([NOISE_SEED] * self.draws_noise_seed)

    def sample_values(self) -> list[list[tuple[str, float | int]]]:
        """The drawn values of every Monte Carlo sample (one empty sample without Monte Carlo)."""
        return draw_samples(self.draws, self.samples, self.seed, self.draws_noise_seed) if self.samples else [[]]

    @property
    def size(self) -> int:
        """How many runs the study has, from its factors' counts (nothing is drawn or made)."""
        return math.prod(len(g.values) for g in self.grid) * max(self.samples, 1) * len(self.controllers)

    def check_size(self, max_runs: int) -> None:
        """ValueError if the study has more than ``max_runs`` runs (``--max-runs``)."""
        if self.size <= max_runs:
            return
        counts = ([f"{len(g.values)} values of {g.key}" for g in self.grid]
                  + [f"{self.samples} samples"] * bool(self.samples) + [f"{len(self.controllers)} controller{'s' * (len(self.controllers) != 1)}"])
        raise ValueError(f"the study has {self.size} runs ({' x '.join(counts)}), more than --max-runs {max_runs}: "
                         f"give fewer values or samples, or a larger --max-runs")

    def runs(self) -> list[Run]:
        """Every run: grid points (the first factor slowest), then samples, then controllers."""
        points = itertools.product(*[[(g.key, v) for v in g.values] for g in self.grid])
        samples = self.sample_values()
        runs = [Run(controller, (*point, *drawn), sample, self.stop, self.step, self.settings, self.errors_from)
                for point in points for sample, drawn in enumerate(samples) for controller in self.controllers]
        seen: dict[str, Run] = {}
        for run in runs:
            if run.run_id in seen:
                what = f"{run.controller}: {run.describe() or 'no factor'}"
                raise ValueError(f"the study has the same run twice ({what}, samples {seen[run.run_id].sample} and "
                                 f"{run.sample}): nothing varies between them")
            seen[run.run_id] = run
        return runs

    def with_types(self, types: dict[str, str]) -> "Study":
        """The study with each grid value converted to its factor's FMI type (``types``: key ->
        "Real" or "Integer"); ValueError for another type, a fraction for an Integer, or an
        Integer factor drawn from a distribution."""
        grid = []
        for g in self.grid:
            kind = types[g.key]
            if kind == "Real":
                grid.append(Grid(g.key, tuple(float(v) for v in g.values)))
            elif kind == "Integer":
                if any(float(v) != int(v) for v in g.values):
                    raise ValueError(f"grid factor {g.key} is an Integer: {list(g.values)} has a fraction")
                grid.append(Grid(g.key, tuple(int(v) for v in g.values)))
            else:
                raise ValueError(f"grid factor {g.key} is a {kind}: a factor must be a Real or an Integer parameter")
        for d in self.draws:
            if types[d.key] != "Real":
                raise ValueError(f"{d.key} is a {types[d.key]}: only a Real parameter can be drawn from a "
                                 f"distribution" + (" (a Monte Carlo study draws the noise seed itself)"
                                                    if d.key == NOISE_SEED else ""))
        return dataclasses.replace(self, grid=tuple(grid))

    def describe(self) -> str:
        """What the study varies, for titles and the summary."""
        parts = [g.describe() for g in self.grid] + [d.describe() for d in self.draws]
        if self.samples:
            parts.append(f"{self.samples} Monte Carlo samples (seed {self.seed}"
                         + (", noise seed drawn per sample)" if self.draws_noise_seed else ")"))
        return "; ".join(parts) or "no factor"

    def as_dict(self) -> dict:
        """The study as plain data (kept with the table)."""
        return {"grid": {g.key: list(g.values) for g in self.grid},
                "draw": {d.key: {"distribution": d.kind, **dict(zip(DISTRIBUTIONS[d.kind], (d.a, d.b)))}
                         for d in self.draws},
                "samples": self.samples, "seed": self.seed, "controllers": list(self.controllers),
                "stop": self.stop, "step": self.step, "errors_from": self.errors_from,
                "set": {s.key: s.text for s in self.settings},
                "factors": self.factors}


def controllers_of(choice: str) -> tuple[str, ...]:
    """``--controller`` / ``controller =``: "fsmc", "smc" or "both"."""
    if choice == "both":
        return CONTROLLERS
    if choice not in CONTROLLERS:
        raise ValueError(f"controller must be fsmc, smc or both, got {choice!r}")
    return (choice,)
