"""Fixtures of the reliability catalogue: the FMU each careless-host case runs on, per runtime."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

STANDALONE_TESTS = Path(__file__).resolve().parents[1] / "fmus" / "standalone"
#: The runtimes the careless-host catalogue runs against.
RUNTIMES = ("python", "c")


@pytest.fixture(scope="session")
def careless_host_fmu(fmu_dir, tmp_path_factory, request):
    """``fmu(runtime, fmi)``: the FMU the careless-host catalogue runs on (built once): the plant's
    pythonfmu FMU, and a standalone FMU of the layer every standalone FMU is made of (the test lag
    of tests/fmus/standalone, the rows' roles filled in from its variables)."""
    from fmus.packaging.standalone import build_standalone_fmu

    built = {}

    def fmu(runtime: str, fmi: int) -> Path:
        if (runtime, fmi) not in built:
            if runtime == "python":
                built[runtime, fmi] = (Path(fmu_dir) / "DualArmPlant.fmu" if fmi == 2 else
                                       request.getfixturevalue("fmi3_fmus")["DualArmPlant"])
            else:
                if str(STANDALONE_TESTS) not in sys.path:
                    sys.path.insert(0, str(STANDALONE_TESTS))
                import lag_fmu

                built[runtime, fmi] = build_standalone_fmu(lag_fmu.TinyLag, tmp_path_factory.mktemp("standalone"), fmi)
        return built[runtime, fmi]

    return fmu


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
