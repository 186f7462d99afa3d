"""lagmodel: the standalone runtime's test library, a first-order lag in C (native.c) with its
parameter dataclass and the library's rules as data, on the protocol of the project's libraries
(plant/validate.py): ``RULES`` of :class:`Rule`, one template per kind, and :func:`checks`, one
check per variable in the order they are made, from which the standalone FMU's table is made.

The dataclass checks its rules in ``__post_init__`` and the first that fails raises a ValueError
with its kind's message: the very rules and messages the standalone FMU checks in C.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

__all__ = ["Rule", "Check", "TEMPLATES", "checks", "LagParameters", "LagDiverged", "LagStateError"]

#: The message of each kind of rule (str.format fields: name, value, i, other, other_value, values).
TEMPLATES = {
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


class Check(NamedTuple):
    """One rule on one variable: the rule, the variable's name, the element's index (1-based; 0 for
    a scalar or a whole vector), the bound's name, the message template."""

    rule: Rule
    name: str
    index: int
    other: str | None
    template: str


def checks(cls) -> tuple[Check, ...]:
    """The checks of the dataclass ``cls`` in order: a vector's rule element by element, but ``increasing``."""
    lengths = {f.name: len(f.default) if isinstance(f.default, tuple) else 0 for f in dataclasses.fields(cls)}
    out = []
    for rule in cls.RULES:
        n = lengths[rule.field]
        if rule.kind == "increasing" or n == 0:
            out.append(Check(rule, rule.field, 0, rule.other, TEMPLATES[rule.kind]))
        else:
            out.extend(Check(rule, f"{rule.field}[{i}]", i, None if rule.other is None else f"{rule.other}[{i}]",
                             TEMPLATES[rule.kind]) for i in range(1, n + 1))
    return tuple(out)


def _fails(kind: str, value, other=None) -> bool:
    return {"finite": lambda: not math.isfinite(value), "positive": lambda: not value > 0.0,
            "non_negative": lambda: not value >= 0.0,
            "non_negative_integer": lambda: not (value >= 0 and float(value).is_integer()),
            "at_most": lambda: not value <= other,
            "increasing": lambda: not all(a < b for a, b in zip(value, value[1:]))}[kind]()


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
        for check in checks(type(self)):
            value = getattr(self, check.rule.field)
            if check.rule.kind == "increasing":
                if _fails("increasing", value):
                    raise ValueError(check.template.format(name=check.name, values=repr(value)))
                continue
            other = getattr(self, check.rule.other) if check.rule.other else None
            if check.index:
                value, other = value[check.index - 1], None if other is None else other[check.index - 1]
            if _fails(check.rule.kind, value, other):
                raise ValueError(check.template.format(name=check.name, value=repr(value), i=check.index,
                                                       other=check.other, other_value=repr(other)))

    def flat(self) -> list[float]:
        """The values as the C model takes them: in order, vectors unrolled, as doubles."""
        out = []
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out.extend(float(x) for x in (value if isinstance(value, tuple) else (value,)))
        return out


class LagDiverged(Exception):
    """The lag's state left [-x_max, x_max] in a step (the FMU discards the step)."""


class LagStateError(ValueError):
    """The lag's state is not finite after a step."""
