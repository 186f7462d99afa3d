"""Fixtures of the fmus tests: the project's three FMUs, built once per test session."""
from __future__ import annotations

from pathlib import Path

import pytest

from fmus.build import build_all


@pytest.fixture(scope="session")
def project_fmus(tmp_path_factory) -> dict[str, Path]:
    """DualArmPlant, MimoFsmcController and LoadTrajectory built by fmus.build.build_all: name -> .fmu."""
    return build_all(tmp_path_factory.mktemp("project_fmus"))
