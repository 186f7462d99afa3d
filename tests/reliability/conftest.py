"""Fixtures of the reliability catalogue: the FMU each careless-host case runs on, per runtime; the
tiny FMUs and their chain as an .ssp (the result-file and output cases)."""
from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def careless_host_fmu(fmu_dir, request):
    """``fmu(runtime, fmi)``: the FMU the careless-host catalogue runs on, the plant's FMU of that
    runtime and FMI version (each built once for the session)."""

    def fmu(runtime: str, fmi: int) -> Path:
        if runtime == "c":
            return request.getfixturevalue("standalone_fmus")["DualArmPlant", fmi]
        return Path(fmu_dir) / "DualArmPlant.fmu" if fmi == 2 else request.getfixturevalue("fmi3_fmus")["DualArmPlant"]

    return fmu


@pytest.fixture(scope="module")
def tiny_fmus(tmp_path_factory):
    """The tiny FMUs (tests/tiny_fmus), built once for the module."""
    from tiny_fmus import build_tiny_fmus

    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus"))


@pytest.fixture(scope="module")
def tiny_ssp(tiny_fmus, tmp_path_factory):
    """The tiny chain as an .ssp whose DefaultExperiment runs from 0 to 0.5 s."""
    from orchestration.master import write_ssp
    from tiny_fmus import chain

    return write_ssp(chain(tiny_fmus), tmp_path_factory.mktemp("ssp") / "chain.ssp", default_experiment=(0.0, 0.5))
