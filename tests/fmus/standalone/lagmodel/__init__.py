"""lagmodel: the standalone runtime's test library, a first-order lag in C (native.c) with its
parameter dataclass and the library's rules as data, as the project's libraries give them.

The parameters are checked in ``__post_init__`` by their rules (:data:`LagParameters.RULES`, in
order; a vector's rule element by element), and the first that fails raises a ValueError with
its kind's message: the very rules and messages the standalone FMU checks in C.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

__all__ = ["Rule", "MESSAGES", "LagParameters", "LagDiverged", "LagStateError"]

#: The message of each kind of rule (str.format fields: name, value, i, other, other_value, values).
MESSAGES = {
    "finite": "{name} must be finite, got {value}",
    "positive": "{name} must be positive, got {value}",
    "non_negative": "{name} must be non-negative, got {value}",
    "non_negative_integer": "{name} must be a non-negative integer, got {value}",
    "at_most": "{name} = {value} m lies beyond its limit {other} = {other_value} m (element {i})",
    "increasing": "{name} must increase strictly, got {values}",
}


class Rule(NamedTuple):
    """One check of a parameter field: its kind, the field, the other field (at_most's bound)."""

    kind: str
    field: str
    other: str | None = None

    @property
    def message(self) -> str:
        return MESSAGES[self.kind]


def _holds(kind: str, value, bound=None) -> bool:
    return {"finite": lambda: math.isfinite(value), "positive": lambda: not value <= 0,
            "non_negative": lambda: not value < 0,
            "non_negative_integer": lambda: not value < 0 and value == math.floor(value),
            "at_most": lambda: not value > bound}[kind]()


@dataclass(frozen=True)
class LagParameters:
    """The lag's parameters, in the order of the FMU's parameter variables."""

    k: float = 2.0
    x_start: float = 0.5
    gain: tuple = (1.0, -2.0)
    offset: tuple = (0.0, 0.0)
    limit: tuple = (1.0, 1.0)
    x_max: float = 1e6
    breakpoints: tuple = (0.1, 0.2, 0.3)
    delay: int = 0
    noise: float = 0.0
    seed: int = 1

    RULES = (Rule("positive", "k"), Rule("finite", "x_start"), Rule("finite", "gain"),
             Rule("at_most", "offset", "limit"), Rule("positive", "limit"), Rule("positive", "x_max"),
             Rule("increasing", "breakpoints"), Rule("non_negative_integer", "delay"))

    def __post_init__(self):
        for rule in self.RULES:
            value = getattr(self, rule.field)
            if rule.kind == "increasing":
                if not all(a < b for a, b in zip(value, value[1:])):
                    raise ValueError(rule.message.format(name=rule.field, values=value))
                continue
            vector = isinstance(value, tuple)
            bounds = getattr(self, rule.other) if rule.other else None
            for i, x in enumerate(value if vector else (value,), start=1):
                bound = (bounds[i - 1] if vector else bounds) if rule.other else None
                if not _holds(rule.kind, x, bound):
                    raise ValueError(rule.message.format(
                        name=f"{rule.field}[{i}]" if vector else rule.field, value=x, i=i if vector else 0,
                        other=(f"{rule.other}[{i}]" if vector else rule.other) if rule.other else "",
                        other_value=bound))

    def flat(self) -> list[float]:
        """The values as the C model takes them: in order, vectors unrolled, as doubles."""
        out = []
        for f in fields(self):
            value = getattr(self, f.name)
            out.extend(float(x) for x in (value if isinstance(value, tuple) else (value,)))
        return out


class LagDiverged(Exception):
    """The lag's state left [-x_max, x_max] in a step (the FMU discards the step)."""


class LagStateError(ValueError):
    """The lag's state is not finite after a step."""
