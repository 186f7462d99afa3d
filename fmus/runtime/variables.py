"""One FMI 2.0 scalar variable of an adapter's table: :class:`Variable`, and :func:`vector`.

A concrete adapter lists its interface as data (see :mod:`fmus.runtime.slave`)::

    variables = (
        Variable("mu", REAL, PARAMETER, unit="1", start=0.3, description="friction coefficient"),
        *vector("u", 4, REAL, INPUT, unit="N.m", start=0.0, description="torque of joint {i}"),
        *vector("theta", 4, REAL, OUTPUT, unit="rad", depends_on=(), description="angle of joint {i}"),
    )

Every entry is checked when it is made, against the legal FMI 2.0 combinations of
causality, variability and initial (FMI 2.0.4, section 2.2.7), so an illegal table fails at
import time, not in ``fmpy validate``.

Units are strings of SI symbols (``"N.m.s/rad"``, ``"kg.m2"``, ``"m/s2"``, ``"1/s"``, and ``"1"``
for dimensionless); :func:`base_unit` turns one into the exponents of the FMI ``BaseUnit``
(kg, m, s, A, K, mol, cd, rad). FMI 2.0 gives only Real variables a unit: Integer and Boolean
variables carry none (the schema has no such attribute), and the table rejects one.
"""
from __future__ import annotations

import math
import re
from dataclasses import KW_ONLY, dataclass
from typing import Callable, Sequence, Union

__all__ = [
    "REAL", "INTEGER", "BOOLEAN", "PARAMETER", "INPUT", "OUTPUT",
    "FIXED", "TUNABLE", "DISCRETE", "CONTINUOUS", "EXACT", "CALCULATED", "APPROX",
    "BASE_UNITS", "Variable", "vector", "base_unit",
]

REAL, INTEGER, BOOLEAN = "Real", "Integer", "Boolean"
PARAMETER, INPUT, OUTPUT = "parameter", "input", "output"
FIXED, TUNABLE, DISCRETE, CONTINUOUS = "fixed", "tunable", "discrete", "continuous"
EXACT, CALCULATED, APPROX = "exact", "calculated", "approx"

#: The exponents an FMI 2.0 ``BaseUnit`` element can carry, in the schema's order.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# Derived SI units in base units (a unit string may use these as symbols too).
_DERIVED = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "Hz": {"s": -1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "C": {"s": 1, "A": 1},
}

# FMI 2.0 structured names as used here: identifier, optionally one or more [i] suffixes,
# dot-separated (the grammar fmpy validates against; quoted names are not needed).
_PART = r"[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+(,[0-9]+)*\])?"
_NAME = re.compile(rf"^{_PART}(\.{_PART})*$")
_FACTOR = re.compile(r"^([A-Za-z]+?)(-?[0-9]+)?$")

_TYPES = (REAL, INTEGER, BOOLEAN)
_CAUSALITIES = (PARAMETER, INPUT, OUTPUT)

Scalar = Union[float, int, bool]


def base_unit(unit: str) -> dict[str, int]:
    """Exponents of the SI base units of ``unit`` (only the non-zero ones).

    The grammar: ``"1"`` (dimensionless), or a product of factors joined by ``.``, optionally
    followed by ``/`` and a second product; a factor is a symbol with an optional integer
    exponent (``m2``, ``s-1``). Symbols are the base units of :data:`BASE_UNITS` and the derived
    units N, J, W, Pa, Hz, V, C. The numerator may be ``1`` (``"1/s"``).

    Raises
    ------
    ValueError
        If ``unit`` does not follow the grammar or uses an unknown symbol.
    """
    if not isinstance(unit, str) or not unit or unit != unit.strip():
        raise ValueError(f"unit {unit!r}: expected a non-empty unit string such as 'N.m' or '1'")
    parts = unit.split("/")
    if len(parts) > 2:
        raise ValueError(f"unit {unit!r}: at most one '/' is allowed")
    exponents: dict[str, int] = {}
    for sign, product in zip((1, -1), parts):
        if product == "1":
            continue
        for factor in product.split("."):
            match = _FACTOR.match(factor)
            if match is None:
                raise ValueError(f"unit {unit!r}: cannot read the factor {factor!r}")
            symbol, power = match.group(1), int(match.group(2) or 1)
            if symbol in BASE_UNITS:
                expansion = {symbol: 1}
            elif symbol in _DERIVED:
                expansion = _DERIVED[symbol]
            else:
                raise ValueError(f"unit {unit!r}: unknown symbol {symbol!r} (known: "
                                 f"{', '.join(BASE_UNITS + tuple(_DERIVED))})")
            for base, exponent in expansion.items():
                exponents[base] = exponents.get(base, 0) + sign * power * exponent
    return {b: exponents[b] for b in BASE_UNITS if exponents.get(b, 0) != 0}


@dataclass(frozen=True)
class Variable:
    """One FMI 2.0 scalar variable of an adapter's table.

    Parameters
    ----------
    name
        FMI structured name, e.g. ``"mu"`` or ``"theta[2]"``.
    type
        ``"Real"``, ``"Integer"`` or ``"Boolean"``.
    causality
        ``"parameter"``, ``"input"`` or ``"output"``.
    description
        What the variable means (required: it goes into the modelDescription).
    unit
        Real variables: a unit string (see :func:`base_unit`), ``"1"`` if dimensionless.
        Integer and Boolean variables: None (FMI 2.0 has no unit for them).
    start
        Parameters and inputs: required (their value before the master sets one).
        Outputs: only with ``initial="exact"``; otherwise the value is calculated.
    variability
        Parameters: ``"fixed"`` (default) or ``"tunable"`` (only if the FMU applies a change
        between steps). Inputs and outputs: ``"continuous"`` (Real only) or ``"discrete"``;
        the default is continuous for Real, discrete otherwise.
    initial
        Outputs only: ``"calculated"`` (default), ``"exact"`` or ``"approx"``.
    depends_on
        Outputs only, required: the names of the inputs the output depends on directly at the
        same communication point (direct feedthrough); ``()`` for none (a state, or a
        function of time and parameters).
    min, max
        Optional bounds (Real and Integer); a value outside them is rejected when set.
    """

    name: str
    type: str
    causality: str
    _: KW_ONLY
    description: str = ""
    unit: str | None = None
    start: Scalar | None = None
    variability: str | None = None
    initial: str | None = None
    depends_on: tuple[str, ...] | None = None
    min: float | int | None = None
    max: float | int | None = None

    def __post_init__(self):
        def fail(problem: str):
            raise ValueError(f"variable {self.name!r}: {problem}")

        if not isinstance(self.name, str) or not _NAME.match(self.name):
            fail("not a legal FMI structured name (identifier, optional [i], dot-separated)")
        if self.type not in _TYPES:
            fail(f"type must be one of {_TYPES}, not {self.type!r}")
        if self.causality not in _CAUSALITIES:
            fail(f"causality must be one of {_CAUSALITIES}, not {self.causality!r}")
        if not isinstance(self.description, str) or not self.description.strip():
            fail("a description is required")

        if self.type == REAL:
            if self.unit is None:
                fail("a Real variable needs a unit ('1' if dimensionless)")
            try:
                base_unit(self.unit)
            except ValueError as e:
                fail(str(e))
        elif self.unit is not None:
            fail(f"FMI 2.0 gives {self.type} variables no unit; leave unit=None")

        variability = self.variability
        if variability is None:
            variability = FIXED if self.causality == PARAMETER else (
                CONTINUOUS if self.type == REAL else DISCRETE)
            object.__setattr__(self, "variability", variability)
        if self.causality == PARAMETER:
            if variability not in (FIXED, TUNABLE):
                fail(f"a parameter is fixed or tunable, not {variability!r}")
        elif variability not in (CONTINUOUS, DISCRETE):
            fail(f"an {self.causality} is continuous or discrete, not {variability!r}")
        if variability == CONTINUOUS and self.type != REAL:
            fail(f"a {self.type} variable cannot be continuous")

        initial = self.initial
        if self.causality == OUTPUT:
            if initial is None:
                initial = CALCULATED
                object.__setattr__(self, "initial", initial)
            if initial not in (CALCULATED, EXACT, APPROX):
                fail(f"an output's initial is calculated, exact or approx, not {initial!r}")
            if self.depends_on is None:
                fail("an output must declare depends_on: the inputs it depends on directly, "
                     "() for none")
            deps = tuple(self.depends_on)
            if isinstance(self.depends_on, str) or not all(isinstance(d, str) for d in deps):
                fail("depends_on must be a tuple of input names")
            if len(set(deps)) != len(deps):
                fail("depends_on lists an input twice")
            object.__setattr__(self, "depends_on", deps)
        else:
            if initial not in (None, EXACT) or (initial is not None and self.causality == INPUT):
                fail(f"initial={initial!r} is not allowed for an {self.causality}")
            if self.causality == PARAMETER:
                object.__setattr__(self, "initial", EXACT)
            if self.depends_on is not None:
                fail("only outputs have depends_on")

        needs_start = self.causality in (PARAMETER, INPUT) or self.initial in (EXACT, APPROX)
        if needs_start and self.start is None:
            fail(f"a start value is required ({self.causality}"
                 f"{', initial=' + self.initial if self.causality == OUTPUT else ''})")
        if not needs_start and self.start is not None:
            fail("an output with initial='calculated' has no start value")
        if self.start is not None:
            object.__setattr__(self, "start", self._coerce(self.start, "start"))

        for bound in ("min", "max"):
            value = getattr(self, bound)
            if value is None:
                continue
            if self.type == BOOLEAN:
                fail(f"a Boolean variable has no {bound}")
            object.__setattr__(self, bound, self._coerce(value, bound))
        if self.min is not None and self.max is not None and self.min > self.max:
            fail(f"min={self.min!r} > max={self.max!r}")
        if self.start is not None and not self.within_bounds(self.start):
            fail(f"start={self.start!r} is outside [{self.min!r}, {self.max!r}]")

    def _coerce(self, value, what: str) -> Scalar:
        """``value`` as the Python type the FMU stores for this variable, or ValueError."""
        if self.type == REAL:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"variable {self.name!r}: {what}={value!r} is not a number")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"variable {self.name!r}: {what}={value!r} is not finite")
            return value
        if self.type == INTEGER:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"variable {self.name!r}: {what}={value!r} is not an integer")
            if not -2**31 <= value < 2**31:
                raise ValueError(f"variable {self.name!r}: {what}={value!r} does not fit fmi2Integer")
            return int(value)
        if not isinstance(value, bool):
            raise ValueError(f"variable {self.name!r}: {what}={value!r} is not a bool")
        return value

    def checked(self, value) -> Scalar:
        """``value`` as this variable's Python type, or a ValueError saying why it is rejected:
        a Real that is not a finite number, or a value outside [min, max]."""
        if self.type == REAL:
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"{self.causality} {self.name} = {value!r} rejected: not a finite number")
        elif self.type == INTEGER:
            value = int(value)
        else:
            value = bool(value)
        if not self.within_bounds(value):
            raise ValueError(f"{self.causality} {self.name} = {value!r} rejected: outside "
                             f"[{self.min!r}, {self.max!r}]")
        return value

    def within_bounds(self, value) -> bool:
        """True if ``value`` respects min and max (always true without bounds)."""
        return ((self.min is None or value >= self.min)
                and (self.max is None or value <= self.max))

    @property
    def base_name(self) -> str:
        """The name without a trailing ``[i]`` index (``"theta"`` for ``"theta[2]"``)."""
        return self.name.split("[", 1)[0] if self.name.endswith("]") else self.name


def vector(name: str, n: int, type: str, causality: str, *,
           description: str, start: Scalar | Sequence[Scalar] | None = None,
           depends_on: Sequence[str] | Callable[[int], Sequence[str]] | None = None,
           **kwargs) -> tuple[Variable, ...]:
    """The scalar variables ``name[1]`` .. ``name[n]`` of a vector (FMI structured naming).

    ``description`` and each entry of ``depends_on`` may contain ``{i}``, replaced by the
    index (``depends_on=("theta_ref[{i}]", "theta[{i}]")``); ``depends_on`` may also be a
    function of the index. ``start`` is one value for all elements or a sequence of ``n``.
    The other keywords are passed to :class:`Variable` unchanged.
    """
    if not isinstance(n, int) or n < 1:
        raise ValueError(f"vector {name!r}: n must be a positive integer, not {n!r}")
    if start is not None and not isinstance(start, (int, float, bool)):
        start = tuple(start)
        if len(start) != n:
            raise ValueError(f"vector {name!r}: {len(start)} start values for {n} elements")
    elements = []
    for i in range(1, n + 1):
        if callable(depends_on):
            deps = tuple(depends_on(i))
        elif depends_on is not None:
            deps = tuple(d.format(i=i) for d in depends_on)
        else:
            deps = None
        elements.append(Variable(
            f"{name}[{i}]", type, causality, description=description.format(i=i),
            start=start[i - 1] if isinstance(start, tuple) else start,
            depends_on=deps, **kwargs))
    return tuple(elements)
