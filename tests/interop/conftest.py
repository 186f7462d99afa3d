"""Session fixtures of the interop tests: the three FMUs and the exported SSP, built once."""
import pytest

from fmus.build import build_all
from interop_support import tiny_fmus
from orchestration.export import export_ssp


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The project's three FMUs, built by this interpreter (so bound to its environment)."""
    folder = tmp_path_factory.mktemp("interop_fmus")
    build_all(folder)
    return folder


@pytest.fixture(scope="session")
def exported_ssp(fmu_dir, tmp_path_factory):
    """``dualarm export-ssp`` of the FSMC closed loop with the default parameters."""
    return export_ssp(tmp_path_factory.mktemp("interop_ssp") / "dual_arm_closed_loop.ssp", fmu_dir)


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """The master's tiny FMUs (source, gain, integrator): plain pythonfmu, for Python hosts."""
    return tiny_fmus(tmp_path_factory.mktemp("interop_tiny_fmus"))
