"""Validation helpers shared by the parameter classes: each error names the value."""
from __future__ import annotations

import math
from typing import Sequence


def check_finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    v = check_finite(name, value)
    if v < 0 or (v == 0 and not allow_zero):
        bound = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be {bound}, got {value!r}")
    return v


def check_vector(name: str, values: Sequence[float], length: int, positive: bool = False,
                 nonnegative: bool = False) -> tuple[float, ...]:
    try:
        items = tuple(values)
    except TypeError:
        raise ValueError(f"{name} must be a sequence of {length} numbers, got {values!r}") from None
    if len(items) != length:
        raise ValueError(f"{name} must have {length} elements, got {len(items)}: {values!r}")
    out = []
    for i, v in enumerate(items, start=1):
        item = f"{name}[{i}]"
        if positive:
            out.append(check_positive(item, v))
        elif nonnegative:
            out.append(check_positive(item, v, allow_zero=True))
        else:
            out.append(check_finite(item, v))
    return tuple(out)


def check_on_links(k_name: str, k: Sequence[float], L_name: str, L: Sequence[float]) -> None:
    """Each centre-of-mass distance k[i] lies on its link: k[i] <= L[i] (a link's mass is between
    its joint and the next; k[i] = L[i] is a point mass at the link's end)."""
    for i, (ki, Li) in enumerate(zip(k, L), start=1):
        if ki > Li:
            raise ValueError(f"{k_name}[{i}] = {ki!r} m lies beyond the end of link {i} "
                             f"({L_name}[{i}] = {Li!r} m): a link's centre of mass is on the link, "
                             f"0 < {k_name}[{i}] <= {L_name}[{i}]")
