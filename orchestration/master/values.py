"""FMI values in one place: Python values of a variable's type, and their text in XML files.

The types are those of FMI 2.0 (Real, Integer, Boolean, String, Enumeration) and of FMI 3.0
(Float32, Float64, Int8 ... UInt64, Boolean, String, Binary, Enumeration); the names tell them
apart, except Boolean, String and Enumeration, whose values are the same in both (an FMI 3.0
Enumeration holds an Int64, an FMI 2.0 one an Integer: its items decide what is allowed).

Three conversions, used wherever a value crosses a boundary:

- :func:`coerce_value`: a Python value to the type of an FMI variable (start values set from
  Python, the values of the command line's ``--set``), checked against the variable's
  ``min``/``max`` and enumeration items (:func:`check_value`);
- :func:`parse_text`: XML or command-line text to a Python value of an FMI type (SSV parameter
  values, modelDescription start values, ``--set VALUE``);
- :func:`format_text`: a Python value to that text, so that reading it back gives the same value
  (Reals in Python's shortest round-trip form, Binary values in hexadecimal).

The integer types and Float32 bound their values as C does (an Int8 holds -128 ... 127, an FMI 2.0
Integer, a C int, -2**31 ... 2**31 - 1): a value beyond is refused with the value given, never
wrapped, whether it comes from Python (:func:`check_value`) or from text (:func:`parse_text`).
"""
from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = ["FMI_TYPES", "FLOAT_TYPES", "INTEGER_RANGES", "coerce_value", "check_value", "item_name", "parse_text",
           "format_text", "start_value", "ssp_type"]

#: FMI 2.0 and FMI 3.0 types of scalar variables.
FMI_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Float32", "Float64", "Int8", "UInt8", "Int16",
             "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Binary")
#: The floating-point types.
FLOAT_TYPES = ("Real", "Float64", "Float32")
#: The integer types -> the values their C type holds (FMI 2.0's Integer is a C int).
INTEGER_RANGES = {
    "Integer": (-2 ** 31, 2 ** 31 - 1),
    **{f"Int{n}": (-2 ** (n - 1), 2 ** (n - 1) - 1) for n in (8, 16, 32, 64)},
    **{f"UInt{n}": (0, 2 ** n - 1) for n in (8, 16, 32, 64)},
}
#: The largest finite Float32.
FLOAT32_MAX = 3.4028234663852886e38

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
    if kind in FLOAT_TYPES:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"expected a real number, got {value!r}")
        return float(value)
    if kind in INTEGER_RANGES or kind == "Enumeration":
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
    if kind == "Binary":
        if not isinstance(value, (bytes, bytearray, memoryview)):
            raise TypeError(f"expected bytes, got {value!r}")
        return bytes(value)
    raise TypeError(f"variables of type {kind} are not supported")


def check_value(variable, value: Any) -> None:
    """Check a value of the variable's Python type against what its modelDescription allows.

    Real, Integer and Enumeration (and the FMI 3.0 floating-point and integer types):
    ``min <= value <= max`` where declared, on the variable or else on its ``declaredType``
    (TypeDefinitions); a NaN is outside any declared bound. The FMI 3.0 integer types also
    refuse a value their C type cannot hold, Float32 a finite value beyond its largest.
    Enumeration: ``value`` must be the value of one of the type's items. Other types, and
    variables without bounds or items, accept any value.

    Raises
    ------
    ValueError
        Naming the value and the allowed range or items.
    """
    kind = variable.type
    if kind not in FLOAT_TYPES and kind not in INTEGER_RANGES and kind != "Enumeration":
        return
    _check_representable(kind, value)
    low, high = _bound(variable, "min"), _bound(variable, "max")
    if (low is not None or high is not None) and (
        value != value or (low is not None and value < low) or (high is not None and value > high)
    ):
        allowed = f"[{'-inf' if low is None else _text(kind, low)}, {'inf' if high is None else _text(kind, high)}]"
        raise ValueError(f"{value!r} is outside the allowed range {allowed}")
    items = _items(variable) if kind == "Enumeration" else []
    if items and not any(int(item.value) == value for item in items):
        raise ValueError(f"{value!r} is the value of no item of the enumeration {_enumeration(variable)}")


def _check_representable(kind: str, value) -> None:
    """Refuse a value the C type of an integer type or Float32 cannot hold (it would wrap)."""
    if kind in INTEGER_RANGES:
        low, high = INTEGER_RANGES[kind]
        if not low <= value <= high:
            raise ValueError(f"{value!r} is outside the range of {kind} [{low}, {high}]")
    elif kind == "Float32" and math.isfinite(value) and abs(value) > FLOAT32_MAX:
        raise ValueError(f"{value!r} is outside the range of Float32 (largest magnitude {FLOAT32_MAX!r})")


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
    return float(text) if variable.type in FLOAT_TYPES else int(text)


def _text(kind: str, bound: float | int) -> str:
    return repr(bound) if kind in FLOAT_TYPES else str(bound)


def parse_text(kind: str, text: str) -> Any:
    """The value of an FMI type ``kind`` written as ``text``, or ``ValueError``.

    Real (Float32, Float64): a float literal; Integer (Int8 ... UInt64): an integer literal;
    Boolean: ``true``/``false``/``1``/``0`` (any case); Enumeration: an integer, or an item
    name (returned as text, for :func:`coerce_value` to resolve); Binary: hexadecimal digits
    (as FMI 3.0 and SSP write them); String: the text itself.
    """
    if kind in FLOAT_TYPES:
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"expected a number, got {text!r}") from None
    if kind in INTEGER_RANGES:
        try:
            value = int(text)
        except ValueError:
            raise ValueError(f"expected an integer, got {text!r}") from None
        _check_representable(kind, value)
        return value
    if kind == "Boolean":
        low = text.strip().lower()
        if low not in _TRUE + _FALSE:
            raise ValueError(f"expected a Boolean (true/false), got {text!r}")
        return low in _TRUE
    if kind == "Enumeration":
        return int(text) if text.strip().lstrip("-").isdigit() else text
    if kind == "Binary":
        try:
            return bytes.fromhex(text)
        except ValueError:
            raise ValueError(f"expected hexadecimal digits, got {text!r}") from None
    return text


def format_text(kind: str, value: Any) -> str:
    """``value`` of the FMI type ``kind`` as XML text that :func:`parse_text` reads back."""
    if kind in FLOAT_TYPES:
        return repr(float(value))
    if kind == "Boolean":
        return "true" if value else "false"
    if kind in INTEGER_RANGES or kind == "Enumeration":
        return str(int(value))
    if kind == "Binary":
        return bytes(value).hex()
    return str(value)


def start_value(variable) -> Any:
    """The start value of a modelDescription variable as a Python value (None if it has none)."""
    return None if variable.start is None else parse_text(variable.type, variable.start)


def ssp_type(kind: str) -> str:
    """The SSP 1.0 type of an FMI type (``ssc:Real`` for every floating-point type, ``ssc:Integer``
    for every integer type; the others are named alike)."""
    if kind in FLOAT_TYPES:
        return "Real"
    return "Integer" if kind in INTEGER_RANGES else kind
