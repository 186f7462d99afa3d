"""The standalone FMU against the pythonfmu FMU of the same adapter: the same calls, the same answers.

Every script of differential_scripts.py and differential_model_scripts.py (careless sequences
included) runs on both FMUs of each test adapter and of each project FMU, in both FMI versions,
each FMU in a process of its own (differential.py); every call's status, every value it returned
(bit for bit) and every message it logged must be the same. What the runtimes answer differently
by design is not called here (serialization, the resource location: test_serialization.py and
the careless-host catalogue).
"""
from __future__ import annotations

import json
import subprocess
import sys

import fmpy
import pytest

from standalone_cases import ADAPTERS, CASES
from ctools import HERE


def _records(fmu, fmi: int, folder) -> dict:
    fmpy.extract(str(fmu), unzipdir=str(folder))
    result = subprocess.run([sys.executable, str(HERE / "differential.py"), str(folder), str(fmi)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, f"{fmu}: exit status {result.returncode}\n{result.stderr[-4000:]}"
    return json.loads(result.stdout)


@pytest.fixture(scope="module")
def runs(fmus_of_both_runtimes, tmp_path_factory):
    """(adapter, fmi) -> (the pythonfmu FMU's records, the standalone FMU's)."""
    cache = {}

    def run(name: str, fmi: int):
        if (name, fmi) not in cache:
            folder = tmp_path_factory.mktemp(f"{name}{fmi}")
            cache[name, fmi] = tuple(_records(fmu, fmi, folder / runtime)
                                     for fmu, runtime in zip(fmus_of_both_runtimes(name, fmi), ("python", "c")))
        return cache[name, fmi]

    return run


@pytest.mark.parametrize("name,fmi", CASES, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_the_standalone_fmu_answers_every_call_as_the_pythonfmu_fmu(runs, name, fmi):
    python, c = runs(name, fmi)
    assert sorted(python) == sorted(c)
    assert len(python) >= 20          # the scripts ran (each returns False only without its variables)
    for script in python:
        for i, (expected, got) in enumerate(zip(python[script], c[script])):
            assert got == expected, f"{script}, call {i}: {expected['call']}"
        assert len(c[script]) == len(python[script]), script


@pytest.mark.parametrize("name,fmi", CASES, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_the_scripts_reach_the_cases_they_are_for(runs, name, fmi):
    """The comparison would hold for two FMUs that fail alike at the start: the scripts must
    reach steps, errors and the messages of each kind."""
    python, _ = runs(name, fmi)
    statuses = {r["status"] for records in python.values() for r in records}
    assert {0, 3} <= statuses
    texts = "\n".join(m[2] for records in python.values() for r in records for m in r["log"])
    expected = ["is not the FMU's time", "the instance is in the error state", "\"it's 100%",
                "must be positive and finite", "cannot be set (value"]
    if name != "LoadTrajectory":      # an FMU with inputs
        expected += ["rejected: not a finite number"]
    if name in ADAPTERS:
        assert len(python) >= 30
        expected += ["is not a finite number", "parameters_changed(offset[1]) failed at t=",
                     "k must be positive, got -1.0",
                     "breakpoints must increase strictly, got (0.1, 0.1, 0.3)", "ValueError: delay = 6 is more than"]
    else:
        assert len(python) >= 20
        expected += {"DualArmPlant": ["k[1] = 1.3 m lies beyond the end of link 1", "ForceSolveError: "],
                     "MimoFsmcController": ["parameters_changed(lambda_smc) failed at t=0.005: ValueError: lambda_smc "
                                            "must be positive, got -1.0"],
                     "LoadTrajectory": ["t_grasp must be non-negative, got -1.0"]}[name]
    for text in expected:
        assert text in texts, text
    if name in ("TinyLag", "DualArmPlant"):
        assert 2 in statuses          # a discarded step
    if name == "TinyLag":
        assert "LagDiverged: x = " in texts and "LagStateError: x = inf" in texts
