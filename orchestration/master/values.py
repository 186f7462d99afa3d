"""FMI values in one place: Python values of a variable's type, and their text in XML files.

Three conversions, used wherever a value crosses a boundary:

- :func:`coerce_value`: a Python value to the type of an FMI variable (start values set from
  Python, the values of the command line's ``--set``);
- :func:`parse_text`: XML or command-line text to a Python value of an FMI type (SSV parameter
  values, modelDescription start values, ``--set VALUE``);
- :func:`format_text`: a Python value to that text, so that reading it back gives the same value
  (Reals in Python's shortest round-trip form).
"""
from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = ["FMI_TYPES", "coerce_value", "parse_text", "format_text", "start_value"]

#: FMI 2.0 types of scalar variables.
FMI_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")

_TRUE, _FALSE = ("true", "1"), ("false", "0")


def coerce_value(variable, value: Any) -> Any:
    """``value`` as the Python type of the FMI variable ``variable`` (a modelDescription
    variable: ``type``, ``declaredType``), or ``TypeError``.

    Real -> float, Integer/Enumeration -> int (an integral float is accepted), Boolean -> bool
    (also from 0/1 or "true"/"false"), String -> str. An Enumeration also accepts an item name.
    """
    kind = variable.type
    if kind == "Real":
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"expected a real number, got {value!r}")
        return float(value)
    if kind in ("Integer", "Enumeration"):
        if kind == "Enumeration" and isinstance(value, str) and variable.declaredType is not None:
            for item in variable.declaredType.items:
                if item.name == value:
                    return int(item.value)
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
