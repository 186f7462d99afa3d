"""FMI values in one place: Python values of a variable's type, and their text in XML files.

Three conversions, used wherever a value crosses a boundary:

- :func:`coerce_value`: a Python value to the type of an FMI variable (start values set from
  Python, the values of the command line's ``--set``), checked against the variable's
  ``min``/``max`` and enumeration items (:func:`check_value`);
- :func:`parse_text`: XML or command-line text to a Python value of an FMI type (SSV parameter
  values, modelDescription start values, ``--set VALUE``);
- :func:`format_text`: a Python value to that text, so that reading it back gives the same value
  (Reals in Python's shortest round-trip form).
"""
from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = ["FMI_TYPES", "coerce_value", "check_value", "item_name", "parse_text", "format_text", "start_value"]

#: FMI 2.0 types of scalar variables.
FMI_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")

_TRUE, _FALSE = ("true", "1"), ("false", "0")


def coerce_value(variable, value: Any) -> Any:
    """``value`` as the Python type of the FMI variable ``variable`` (a modelDescription
    variable: ``type``, ``declaredType``, ``min``, ``max``), checked by :func:`check_value`.

    Real -> float, Integer/Enumeration -> int (an integral float is accepted), Boolean -> bool
    (also from 0/1 or "true"/"false"), String -> str. An Enumeration also accepts an item name.

    Raises
    ------
    TypeError
        If ``value`` cannot be converted to the variable's type.
    ValueError
        If the converted value lies outside the variable's ``min``/``max`` or is no item of its
        enumeration (see :func:`check_value`).
    """
    converted = _convert(variable, value)
    check_value(variable, converted)
    return converted


def _convert(variable, value: Any) -> Any:
    """``value`` as the Python type of ``variable`` (no range check), or ``TypeError``."""
    kind = variable.type
    if kind == "Real":
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"expected a real number, got {value!r}")
        return float(value)
    if kind in ("Integer", "Enumeration"):
        items = _items(variable)
        if kind == "Enumeration" and isinstance(value, str) and items:
            for item in items:
                if item.name == value:
                    return int(item.value)
            raise ValueError(f"{value!r} is no item of the enumeration {_enumeration(variable)}")
        if isinstance(value, bool):
            raise TypeError(f"expected an integer, got {value!r}")
        if isinstance(value, numbers.Integral):
            return int(value)
        if isinstance(value, numbers.Real) and math.isfinite(value) and float(value).is_integer():
            return int(value)
        raise TypeError(f"expected an integer, got {value!r}")
    if kind == "Boolean":
        if isinstance(value, str) and value.lower() in _TRUE + _FALSE:
            return value.lower() in _TRUE
        if isinstance(value, (bool, numbers.Integral)) and int(value) in (0, 1):
            return bool(value)
        raise TypeError(f"expected a boolean, got {value!r}")
    if kind == "String":
        if not isinstance(value, str):
            raise TypeError(f"expected a string, got {value!r}")
        return value
    raise TypeError(f"variables of type {kind} are not supported")


def check_value(variable, value: Any) -> None:
    """Check a value of the variable's Python type against what its modelDescription allows.

    Real, Integer and Enumeration: ``min <= value <= max`` where declared, on the variable or
    else on its ``declaredType`` (TypeDefinitions); a NaN is outside any declared bound.
    Enumeration: ``value`` must be the value of one of the type's items. Other types, and
    variables without bounds or items, accept any value.

    Raises
    ------
    ValueError
        Naming the value and the allowed range or items.
    """
    kind = variable.type
    if kind not in ("Real", "Integer", "Enumeration"):
        return
    low, high = _bound(variable, "min"), _bound(variable, "max")
    if (low is not None or high is not None) and (
        value != value or (low is not None and value < low) or (high is not None and value > high)
    ):
        allowed = f"[{'-inf' if low is None else _text(kind, low)}, {'inf' if high is None else _text(kind, high)}]"
        raise ValueError(f"{value!r} is outside the allowed range {allowed}")
    items = _items(variable) if kind == "Enumeration" else []
    if items and not any(int(item.value) == value for item in items):
        raise ValueError(f"{value!r} is the value of no item of the enumeration {_enumeration(variable)}")


def item_name(variable, value: int) -> str | None:
    """The name of the item of an Enumeration variable's type whose value is ``value`` (None if
    there is none, or the variable has no declared items)."""
    return next((item.name for item in _items(variable) if int(item.value) == int(value)), None)


def _items(variable) -> list:
    declared = getattr(variable, "declaredType", None)
    return list(getattr(declared, "items", None) or [])


def _enumeration(variable) -> str:
    """``Name (items: A=1, B=2)`` for error messages."""
    listed = ", ".join(f"{item.name}={item.value}" for item in _items(variable))
    return f"{variable.declaredType.name} (items: {listed})"


def _bound(variable, which: str) -> float | int | None:
    """The variable's ``min`` or ``max`` (else its declared type's) as a number, or None."""
    text = getattr(variable, which, None)
    if text is None:
        text = getattr(getattr(variable, "declaredType", None), which, None)
    if text is None:
        return None
    return float(text) if variable.type == "Real" else int(text)


def _text(kind: str, bound: float | int) -> str:
    return repr(bound) if kind == "Real" else str(bound)


def parse_text(kind: str, text: str) -> Any:
    """The value of an FMI type ``kind`` written as ``text``, or ``ValueError``.

    Real: a float literal; Integer: an integer literal; Boolean: ``true``/``false``/``1``/``0``
    (any case); Enumeration: an integer, or an item name (returned as text, for
    :func:`coerce_value` to resolve); String: the text itself.
    """
    if kind == "Real":
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"expected a number, got {text!r}") from None
    if kind == "Integer":
        try:
            return int(text)
        except ValueError:
            raise ValueError(f"expected an integer, got {text!r}") from None
    if kind == "Boolean":
        low = text.strip().lower()
        if low not in _TRUE + _FALSE:
            raise ValueError(f"expected a Boolean (true/false), got {text!r}")
        return low in _TRUE
    if kind == "Enumeration":
        return int(text) if text.strip().lstrip("-").isdigit() else text
    return text


def format_text(kind: str, value: Any) -> str:
    """``value`` of the FMI type ``kind`` as XML text that :func:`parse_text` reads back."""
    if kind == "Real":
        return repr(float(value))
    if kind == "Boolean":
        return "true" if value else "false"
    if kind in ("Integer", "Enumeration"):
        return str(int(value))
    return str(value)


def start_value(variable) -> Any:
    """The start value of a modelDescription variable as a Python value (None if it has none)."""
    return None if variable.start is None else parse_text(variable.type, variable.start)
