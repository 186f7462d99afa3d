"""The parameter rules of the libraries, as data: each error names the value.

A parameter dataclass (:class:`~plant.parameters.PlantParameters`, the controller's and the
trajectory's) declares its ``RULES``, a tuple of :class:`Rule` in the order it checks them, and
calls :func:`validate` in ``__post_init__``. Validation is two steps:

1. Coercion (Python only): every field takes the shape and type of its default, a vector a tuple
   of that many floats, a Real a float, an integer an int, a flag a bool. A value that cannot be
   made so is an error here (an FMU's table fixes shape and type, so an FMU never sees these).
2. The rules, one :data:`TEMPLATES` message per kind. A rule on a vector checks its elements in
   order (``k[1]`` .. ``k[4]``), except ``increasing``, which is a rule on the whole vector.

The standalone FMUs check the very same rules in C: their generated table is made from
:func:`checks` (one entry per variable checked, with its template), so the two runtimes refuse
the same values with the same message. The templates' fields are ``{name}`` (``"k[2]"``),
``{value}`` (its value as Python's ``repr`` writes it: an int for an integer field), ``{i}``
(the element's index in the name, 1-based; 0 for a scalar), ``{other}`` and ``{other_value}``
(``at_most``'s bound, ``"L[2]"``) and ``{values}`` (``increasing``'s vector as a tuple of floats).
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, NamedTuple

__all__ = ["KINDS", "TEMPLATES", "Rule", "Check", "checks", "validate"]

#: The kinds of rule (fmus/c/standalone/model.h, FMUS_RULE_*, in this order).
KINDS = ("finite", "positive", "non_negative", "non_negative_integer", "at_most", "increasing")

#: The message of each kind.
TEMPLATES = {
    "finite": "{name} must be finite, got {value}",
    "positive": "{name} must be positive, got {value}",
    "non_negative": "{name} must be non-negative, got {value}",
    "non_negative_integer": "{name} must be a non-negative integer, got {value}",
    # the on-link rule, k[i] <= L[i]: a link's mass is between its joint and the next (k[i] = L[i]
    # is a point mass at the link's end)
    "at_most": ("{name} = {value} m lies beyond the end of link {i} ({other} = {other_value} m): "
                "a link's centre of mass is on the link, 0 < {name} <= {other}"),
    "increasing": "{name} must be strictly increasing, got {values}",
}


class Rule(NamedTuple):
    """One rule of a parameter dataclass: ``kind`` (of :data:`KINDS`) on the field ``field``;
    ``other`` is ``at_most``'s bound (a field of the same length)."""

    kind: str
    field: str
    other: str | None = None


class Check(NamedTuple):
    """One rule on one variable, as the library checks it (and the standalone FMU's table holds it).

    Attributes
    ----------
    rule : Rule
        The rule it comes from (its kind, field and bound's field).
    name : str
        The variable: ``"mu"``, ``"k[2]"``; for ``increasing`` the vector's name.
    index : int
        The element's index in ``name`` (1-based), 0 for a scalar or a whole vector.
    other : str or None
        ``at_most``'s bound, ``"L[2]"``.
    template : str
        The message, :data:`TEMPLATES` of the kind.
    """

    rule: Rule
    name: str
    index: int
    other: str | None
    template: str

    @property
    def kind(self) -> str:
        return self.rule.kind


def _length(default: Any) -> int:
    """The number of variables of a field whose default is ``default`` (0: a scalar)."""
    return len(default) if isinstance(default, tuple) else 0


_fields = functools.cache(dataclasses.fields)


@functools.cache
def checks(cls) -> tuple[Check, ...]:
    """Every check of the dataclass ``cls``, in the order :func:`validate` makes them: its
    ``RULES`` with the vector rules expanded element by element."""
    lengths = {f.name: _length(f.default) for f in dataclasses.fields(cls)}
    out = []
    for rule in cls.RULES:
        if rule.kind not in TEMPLATES:
            raise ValueError(f"{cls.__name__}: unknown rule kind {rule.kind!r}")
        n, template = lengths[rule.field], TEMPLATES[rule.kind]
        if rule.kind == "increasing" or n == 0:
            out.append(Check(rule, rule.field, 0, rule.other, template))
            continue
        for i in range(1, n + 1):
            other = None if rule.other is None else f"{rule.other}[{i}]"
            out.append(Check(rule, f"{rule.field}[{i}]", i, other, template))
    return tuple(out)


def _fails(kind: str, value, other=None) -> bool:
    if kind == "finite":
        return not math.isfinite(value)
    if kind == "positive":
        return not value > 0.0
    if kind == "non_negative":
        return not value >= 0.0
    if kind == "non_negative_integer":
        return not (value >= 0 and float(value).is_integer())
    if kind == "at_most":
        return not value <= other
    return not all(lo < hi for lo, hi in zip(value, value[1:]))   # increasing


def _coerce(name: str, value, default):
    """``value`` in the shape and type of ``default``, or a ValueError naming ``name``."""
    if isinstance(default, bool):
        return bool(value)
    if isinstance(default, int):
        try:
            integral = not isinstance(value, bool) and (isinstance(value, int) or float(value).is_integer())
        except (TypeError, ValueError):
            integral = False
        if not integral:
            raise ValueError(TEMPLATES["non_negative_integer"].format(name=name, value=repr(value)))
        return int(value)
    if isinstance(default, tuple):
        try:
            items = tuple(value)
        except TypeError:
            raise ValueError(f"{name} must be a sequence of {len(default)} numbers, got {value!r}") from None
        if len(items) != len(default):
            raise ValueError(f"{name} must have {len(default)} elements, got {len(items)}: {value!r}")
        return tuple(_number(f"{name}[{i}]", v) for i, v in enumerate(items, start=1))
    return _number(name, value)


def _number(name: str, value) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None


def validate(instance) -> None:
    """Coerce the fields of the frozen dataclass ``instance`` (in place) and check its ``RULES``.

    Raises
    ------
    ValueError
        For the first field that cannot be coerced, else for the first check that fails, with
        its message.
    """
    cls = type(instance)
    values: dict[str, Any] = {}
    for f in _fields(cls):
        values[f.name] = _coerce(f.name, getattr(instance, f.name), f.default)
        object.__setattr__(instance, f.name, values[f.name])
    for check in checks(cls):
        rule = check.rule
        value = values[rule.field]
        if rule.kind == "increasing":
            if _fails("increasing", value):
                raise ValueError(check.template.format(name=check.name, values=repr(value)))
            continue
        if check.index:
            value = value[check.index - 1]
        other_value = None if rule.other is None else values[rule.other]
        if check.index and other_value is not None:
            other_value = other_value[check.index - 1]
        if _fails(rule.kind, value, other_value):
            raise ValueError(check.template.format(name=check.name, value=repr(value), i=check.index,
                                                   other=check.other, other_value=repr(other_value)))
