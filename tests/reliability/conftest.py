"""Fixtures of the reliability catalogue: the FMU each careless-host case runs on, per runtime (the
tiny FMUs and their chain as an .ssp are tests/conftest.py's)."""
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
