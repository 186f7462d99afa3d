"""An FMU class's variable table, compiled once: what the FMI calls look up at run time.

The value reference of a variable is its position in the flattened table (0-based). Vectors
``name[1]`` .. ``name[n]`` are looked up by their base name.
"""
from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

from .variables import BOOLEAN, FIXED, INPUT, INTEGER, OUTPUT, PARAMETER, REAL, TUNABLE, Variable

__all__ = ["VariableTable", "flatten", "check_table", "all_finite"]

_DEFAULT_STARTS = {REAL: 0.0, INTEGER: 0, BOOLEAN: False}
_TYPES = (REAL, INTEGER, BOOLEAN)


def all_finite(values) -> bool:
    """True if every value is a finite number (inf - inf and nan - nan are nan): one sum, no loop."""
    try:
        total = sum(values)
    except TypeError:
        return False
    return total - total == 0.0


def flatten(entries: Iterable) -> tuple[Variable, ...]:
    """The table as a flat tuple: nested sequences of variables (from :func:`vector`) unrolled."""
    flat = []
    for entry in entries:
        if isinstance(entry, Variable):
            flat.append(entry)
        elif isinstance(entry, (list, tuple)):
            flat.extend(flatten(entry))
        else:
            raise TypeError(f"a variable table holds Variable entries, not {entry!r}")
    return tuple(flat)


def check_table(variables: Sequence[Variable]) -> None:
    """Check a whole table: unique names, depends_on naming inputs of the table, vectors 1..n.

    Raises
    ------
    ValueError
        On the first problem found, naming the variable.
    """
    names: set[str] = set()
    for v in variables:
        if v.name in names:
            raise ValueError(f"variable {v.name!r} is declared twice")
        names.add(v.name)
    inputs = {v.name for v in variables if v.causality == INPUT}
    for v in variables:
        for dep in v.depends_on or ():
            if dep not in inputs:
                raise ValueError(f"variable {v.name!r}: depends_on names {dep!r}, "
                                 f"which is not an input of this table")
    indices: dict[str, list[int]] = {}
    for v in variables:
        if v.base_name != v.name:
            index = v.name[len(v.base_name) + 1:-1]
            if not index.isdigit():
                raise ValueError(f"variable {v.name!r}: only one-dimensional vectors are supported")
            indices.setdefault(v.base_name, []).append(int(index))
    for base, found in indices.items():
        if base in names:
            raise ValueError(f"{base!r} is both a scalar and a vector")
        if sorted(found) != list(range(1, len(found) + 1)):
            raise ValueError(f"vector {base!r}: indices {sorted(found)} are not 1..{len(found)}")


def _blocks(refs: Sequence[int]) -> tuple[slice, ...]:
    """The sorted value references ``refs`` as slices of consecutive ones."""
    blocks: list[list[int]] = []
    for vr in refs:
        if blocks and vr == blocks[-1][1]:
            blocks[-1][1] += 1
        else:
            blocks.append([vr, vr + 1])
    return tuple(slice(a, b) for a, b in blocks)


class VariableTable:
    """The variables of one FMU class, by value reference, with the sets the hot paths test.

    Parameters
    ----------
    entries : iterable
        :class:`~fmus.runtime.variables.Variable` entries, vectors from
        :func:`~fmus.runtime.variables.vector` nested or not; checked as a whole.

    Attributes
    ----------
    variables : tuple of Variable
        The flat table; ``variables[vr]`` is the variable with value reference ``vr``.
    start_values : tuple
        Each variable's start (a calculated output starts at 0 or False).
    of_type : dict
        FMI type -> the value references of that type.
    free_inputs : dict
        FMI type -> the inputs of that type without bounds (the setters' fast path).
    feedthrough : frozenset
        The inputs some output depends on directly (setting one makes the outputs stale).
    real_outputs : tuple
        The Real outputs (checked to be finite after every computation).
    real_output_blocks : tuple of slice
        The same as runs of consecutive value references (the check's slices).
    tunable : frozenset
        The tunable parameters.
    """

    def __init__(self, entries: Iterable):
        table = flatten(entries)
        check_table(table)
        self.variables = table
        self._by_name = {v.name: vr for vr, v in enumerate(table)}
        vectors: dict[str, list[tuple[int, int]]] = {}
        for vr, v in enumerate(table):
            if v.base_name != v.name:
                vectors.setdefault(v.base_name, []).append((int(v.name[len(v.base_name) + 1:-1]), vr))
        self._vectors = {base: tuple(vr for _, vr in sorted(items)) for base, items in vectors.items()}
        self.start_values = tuple(_DEFAULT_STARTS[v.type] if v.start is None else v.start for v in table)

        def refs(predicate) -> frozenset[int]:
            return frozenset(vr for vr, v in enumerate(table) if predicate(v))

        self.of_type = {t: refs(lambda v, t=t: v.type == t) for t in _TYPES}
        self.free_inputs = {t: refs(lambda v, t=t: v.type == t and v.causality == INPUT
                                    and v.min is None and v.max is None) for t in _TYPES}
        self.feedthrough = frozenset(self._by_name[d] for v in table for d in (v.depends_on or ()))
        self.real_outputs = tuple(sorted(refs(lambda v: v.type == REAL and v.causality == OUTPUT)))
        self.real_output_blocks = _blocks(self.real_outputs)
        self.tunable = refs(lambda v: v.causality == PARAMETER and v.variability == TUNABLE)

    def __len__(self) -> int:
        return len(self.variables)

    def __getitem__(self, vr: int) -> Variable:
        return self.variables[vr]

    def ref(self, name: str) -> int:
        """The value reference of the variable ``name`` (KeyError if there is none)."""
        return self._by_name[name]

    def refs(self, base: str) -> tuple[int, ...]:
        """The value references of the vector ``base[1]`` .. ``base[n]``, in index order."""
        return self._vectors[base]

    def block(self, names: Sequence[str]) -> slice:
        """The value references of the variables ``names`` as one slice of the value arrays
        (``values.reals[table.block(names)] = ...``: the hot paths' one copy); the variables must
        follow each other in the table in this order (TypeError if not, KeyError for a name
        that is none)."""
        refs = [self._by_name[name] for name in names]
        if not refs or refs != list(range(refs[0], refs[0] + len(refs))):
            raise TypeError(f"{', '.join(names)} do not follow each other in the table")
        return slice(refs[0], refs[0] + len(refs))

    def describe_wrong_ref(self, vr, type_: str) -> str:
        """Why ``vr`` is not a value reference of a ``type_`` variable."""
        if isinstance(vr, int) and 0 <= vr < len(self.variables):
            v = self.variables[vr]
            return f"value reference {vr} ({v.name}) is {v.type}, not {type_}"
        return f"value reference {vr!r} does not exist"

    def check_values(self, vrs, values, type_: str, initialized: bool) -> tuple[list[str], list[tuple[int, Any]]]:
        """(problems, changes) of setting ``values`` of type ``type_`` to ``vrs``: why a value is
        rejected (a wrong reference, an output, a fixed parameter once ``initialized``, a value
        its variable rejects), and the checked (vr, value) pairs of the others."""
        problems: list[str] = []
        changes: list[tuple[int, Any]] = []
        of_type = self.of_type[type_]
        if len(vrs) != len(values):
            return [f"{len(vrs)} value references but {len(values)} values"], changes
        for vr, x in zip(vrs, values):
            if vr not in of_type:
                problems.append(self.describe_wrong_ref(vr, type_))
                continue
            v = self.variables[vr]
            if v.causality == OUTPUT:
                problems.append(f"output {v.name} cannot be set (value {x!r} rejected)")
            elif v.causality == PARAMETER and v.variability == FIXED and initialized:
                problems.append(f"fixed parameter {v.name} cannot be changed after initialization "
                                f"(value {x!r} rejected)")
            else:
                try:
                    changes.append((vr, v.checked(x)))
                except ValueError as exc:
                    problems.append(str(exc))
        return problems, changes

    def bad_output(self, values: Sequence) -> tuple[int, str] | None:
        """(value reference, what is wrong) of the first Real output in ``values`` that is not a
        finite float, or None if they all are."""
        outputs = self.real_outputs
        if all_finite([values[vr] for vr in outputs]):
            return None
        for vr in outputs:
            x = values[vr]
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                return vr, f"is not a float but {type(x).__name__}"
            if not math.isfinite(x):
                return vr, "is not a finite number"
        return None  # the sum overflowed, the values are fine
