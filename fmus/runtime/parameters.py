"""Parameter variables generated from a library's frozen parameter dataclass.

The starts are the dataclass defaults, so the FMUs and the libraries cannot disagree
on a default; vector fields (4- or 5-tuples) become ``name[1]`` .. ``name[n]``.
"""
from __future__ import annotations

import dataclasses
import functools

from .variables import BOOLEAN, FIXED, INTEGER, PARAMETER, REAL, Variable, vector


def parameter_variables(defaults, spec: dict[str, tuple[str | None, str]],
                        variability: dict[str, str] | None = None) -> tuple[Variable, ...]:
    """Variables for every field of the dataclass instance ``defaults``.

    ``spec[field] = (unit, description)``; a field missing from ``spec`` is an error, so
    a parameter added to a library cannot silently miss its FMU variable.
    """
    variability = variability or {}
    out: list[Variable] = []
    fields = [f.name for f in dataclasses.fields(defaults)]
    missing = [f for f in fields if f not in spec]
    extra = [name for name in spec if name not in fields]
    if missing or extra:
        raise ValueError(f"{type(defaults).__name__}: parameter table out of step with the library "
                         f"(no unit/description for {missing}; unknown {extra})")
    for name in fields:
        unit, description = spec[name]
        value = getattr(defaults, name)
        kind = variability.get(name, FIXED)
        if isinstance(value, tuple):
            out.extend(vector(name, len(value), REAL, PARAMETER, unit=unit, start=tuple(map(float, value)),
                              variability=kind, description=description))
        elif isinstance(value, bool):
            out.append(Variable(name, BOOLEAN, PARAMETER, start=value, variability=kind, description=description))
        elif isinstance(value, int) and not isinstance(value, bool) and unit is None:
            out.append(Variable(name, INTEGER, PARAMETER, start=value, variability=kind, description=description))
        else:
            out.append(Variable(name, REAL, PARAMETER, unit=unit, start=float(value), variability=kind,
                                description=description))
    return tuple(out)


def read_parameters(slave, cls):
    """Build the dataclass ``cls`` from the slave's current parameter values."""
    values = slave.values
    return cls(**{name: tuple(values[vr] for vr in place) if isinstance(place, tuple) else values[place]
                  for name, place in _places(slave.table, cls)})


@functools.lru_cache(maxsize=None)
def _places(table, cls) -> tuple[tuple[str, int | tuple[int, ...]], ...]:
    """Where each field of ``cls`` is in ``table``: the value reference of a scalar, those of a
    vector's elements (found once per FMU class: its slaves read them at every set-up)."""
    places = []
    for f in dataclasses.fields(cls):
        try:
            places.append((f.name, table.refs(f.name)))
        except KeyError:
            places.append((f.name, table.ref(f.name)))
    return tuple(places)
