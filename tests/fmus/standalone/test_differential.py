"""The standalone FMU against the pythonfmu FMU of the same adapter: the same calls, the same answers.

Every script of differential_scripts.py (careless sequences included) runs on both FMUs of each
test adapter in both FMI versions, each FMU in a process of its own (differential.py); every
call's status, every value it returned (bit for bit) and every message it logged must be the
same. What the runtimes answer differently by design is not called here (serialization, the
resource location: test_standalone_fmus.py and the careless-host catalogue).
"""
from __future__ import annotations

import json
import subprocess
import sys

import fmpy
import pytest

from conftest import ADAPTERS
from ctools import HERE

CASES = [(name, fmi) for name, versions in ADAPTERS.items() for fmi in versions]


def _records(fmu, fmi: int, folder) -> dict:
    fmpy.extract(str(fmu), unzipdir=str(folder))
    result = subprocess.run([sys.executable, str(HERE / "differential.py"), str(folder), str(fmi)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, f"{fmu}: exit status {result.returncode}\n{result.stderr[-4000:]}"
    return json.loads(result.stdout)


@pytest.fixture(scope="module")
def runs(lag_fmus, tmp_path_factory):
    """(adapter, fmi) -> (the pythonfmu FMU's records, the standalone FMU's)."""
    cache = {}

    def run(name: str, fmi: int):
        if (name, fmi) not in cache:
            folder = tmp_path_factory.mktemp(f"{name}{fmi}")
            cache[name, fmi] = tuple(_records(lag_fmus[name, runtime, fmi], fmi, folder / runtime)
                                     for runtime in ("python", "c"))
        return cache[name, fmi]

    return run


@pytest.mark.parametrize("name,fmi", CASES, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_the_standalone_fmu_answers_every_call_as_the_pythonfmu_fmu(runs, name, fmi):
    python, c = runs(name, fmi)
    assert sorted(python) == sorted(c)
    assert len(python) >= 25          # the scripts ran (each returns False only without its variables)
    for script in python:
        for i, (expected, got) in enumerate(zip(python[script], c[script])):
            assert got == expected, f"{script}, call {i}: {expected['call']}"
        assert len(c[script]) == len(python[script]), script


@pytest.mark.parametrize("name,fmi", CASES, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_the_scripts_reach_the_cases_they_are_for(runs, name, fmi):
    """The comparison would hold for two FMUs that fail alike at the start: the scripts must
    reach steps, discards, errors and the messages of each kind."""
    python, _ = runs(name, fmi)
    statuses = {r["status"] for records in python.values() for r in records}
    assert {0, 3} <= statuses
    texts = "\n".join(m[2] for records in python.values() for r in records for m in r["log"])
    for expected in ("is not the FMU's time", "parameters_changed(offset[1]) failed at t=",
                     "k must be positive, got -1.0", "breakpoints must increase strictly, got (0.1, 0.1, 0.3)",
                     "ValueError: delay = 6 is more than", "is not a finite number",
                     "the instance is in the error state", "\"it's 100%"):
        assert expected in texts, expected
    if name == "TinyLag":
        assert 2 in statuses and "LagDiverged: x = " in texts and "LagStateError: x = inf" in texts
