"""Fixtures of the fmus tests: the project's three FMUs, built once per test session."""
from __future__ import annotations

from pathlib import Path

import pytest

from fmus.packaging import FMUS


@pytest.fixture(scope="session")
def project_fmus(fmu_dir) -> dict[str, Path]:
    """DualArmPlant, MimoFsmcController and LoadTrajectory (built once, tests/conftest.py): name -> .fmu."""
    return {name: fmu_dir / f"{name}.fmu" for name in FMUS}
