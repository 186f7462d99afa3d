"""The careless-host catalogue's runtimes, and the variables a row's message names (a module, not
the conftest: the test modules import it)."""
from __future__ import annotations

from pathlib import Path

#: The runtimes the careless-host catalogue runs against.
RUNTIMES = ("python", "c")

#: The roles a row's message may name (filled in by :func:`fill`), as they are written there.
ROLE = {name: "{" + name + "}" for name in ("input", "integer", "boolean", "parameter", "output_vr", "time_vr")}


def fill(message: str, names: dict) -> str:
    """``message`` with each :data:`ROLE` replaced by the FMU's (no other braces are touched)."""
    for role, written in ROLE.items():
        message = message.replace(written, str(names[role]))
    return message


def roles(folder: Path) -> dict:
    """The variables the careless hosts use (raw_host.Host's), by role, for a row's message:
    input, integer, boolean, parameter, and the value references of the first Real output and of
    FMI 3.0's time."""
    import fmpy

    md = fmpy.read_model_description(str(folder))
    real, integer = ("Real", "Integer") if md.fmiVersion == "2.0" else ("Float64", "Int32")

    def first(type_, *causalities, variability=None):
        return next(v for v in md.modelVariables if v.type == type_ and v.causality in causalities
                    and variability in (None, v.variability))

    return {"input": first(real, "input").name, "integer": first(integer, "parameter", "input").name,
            "boolean": first("Boolean", "input").name, "parameter": first(real, "parameter", variability="fixed").name,
            "output_vr": first(real, "output").valueReference,
            "time_vr": next((v.valueReference for v in md.modelVariables if v.name == "time"), None)}
