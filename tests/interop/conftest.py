"""Session fixtures of the interop tests: the exported SSP (the FMUs: tests/conftest.py::fmu_dir)."""
import pytest

from interop_support import tiny_fmus
from orchestration.dualarm.export import export_ssp


@pytest.fixture(scope="session")
def exported_ssp(fmu_dir, tmp_path_factory):
    """``dualarm export-ssp`` of the FSMC closed loop with the default parameters."""
    return export_ssp(tmp_path_factory.mktemp("interop_ssp") / "dual_arm_closed_loop.ssp", fmu_dir)


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """The master's tiny FMUs (source, gain, integrator): plain pythonfmu, for Python hosts."""
    return tiny_fmus(tmp_path_factory.mktemp("interop_tiny_fmus"))
