"""The careless-host catalogue of both FMI versions (test_foreign_host.py, test_misuse3.py): a row
(:class:`Case`), the runtimes it runs against, its cases run on an FMU (:func:`outcomes_of`) and
a row checked against its case's outcome (:func:`check`), the variables a row's message names
filled in from the FMU's (a module, not the conftest: the test modules import it)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, NamedTuple, Sequence

#: The runtimes the careless-host catalogue runs against.
RUNTIMES = ("python", "c")

#: The roles a row's message may name (filled in by :func:`fill`), as they are written there.
ROLE = {name: "{" + name + "}" for name in ("input", "integer", "boolean", "parameter", "output_vr", "time_vr")}


class Case(NamedTuple):
    name: str
    observed: dict
    log: str | None = None
    stderr: str | None = None
    c: tuple[dict, str | None] | None = None   # (observed, log) of the standalone FMU, where it differs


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


def outcomes_of(host: Path, fmi: int, cases: Sequence[Case], careless_host_fmu, tmp_path_factory) -> Callable:
    """``outcomes(runtime)``: every case of the careless host ``host`` run once on the runtime's
    FMI ``fmi`` FMU, extracted into a folder whose path has a space, two at a time, each in its
    own process; (the results by case, the roles of the FMU's variables)."""
    import fmpy

    cache = {}

    def of(runtime: str):
        if runtime not in cache:
            folder = tmp_path_factory.mktemp("with space") / "fmu"
            fmpy.extract(str(careless_host_fmu(runtime, fmi)), unzipdir=str(folder))

            def run(case: Case) -> subprocess.CompletedProcess:
                return subprocess.run([sys.executable, str(host), str(folder), case.name], capture_output=True,
                                      text=True, timeout=120)

            with ThreadPoolExecutor(max_workers=max(os.cpu_count() or 1, 2)) as pool:
                cache[runtime] = dict(zip((c.name for c in cases), pool.map(run, cases))), roles(folder)
        return cache[runtime]

    return of


def check(outcomes: Callable, case: Case, runtime: str) -> None:
    """The case ran to its end and observed what its row says (the standalone FMU's ``c`` where it
    has one), logged the row's message (nothing without one), printed its ``stderr``."""
    results, names = outcomes(runtime)
    process = results[case.name]
    assert process.returncode == 0, f"exit status {process.returncode}\n{process.stderr[-3000:]}"
    observed = json.loads(process.stdout)
    log = "\n".join(text for _, text in observed.pop("log"))
    expected, message = case.c if runtime == "c" and case.c else (case.observed, case.log)
    assert observed == expected, log
    if message is None:
        assert log == ""
    else:
        assert fill(message, names) in log
    if case.stderr is not None:
        assert case.stderr in process.stderr
