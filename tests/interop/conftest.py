"""Session fixtures of the interop tests: the exported SSPs (the FMUs: tests/conftest.py::fmu_dir,
standalone_fmus)."""
import pytest

from fmus.packaging.names import RUNTIMES
from interop_support import tiny_fmus
from orchestration.dualarm.export import export_ssp


@pytest.fixture(scope="session")
def exported_ssp(fmu_dir, tmp_path_factory):
    """``dualarm export-ssp`` of the FSMC closed loop with the default parameters (pythonfmu's FMUs)."""
    return export_ssp(tmp_path_factory.mktemp("interop_ssp") / "dual_arm_closed_loop.ssp", fmu_dir)


@pytest.fixture(scope="session")
def exported_standalone_ssp(fmu_dir, standalone_fmus, tmp_path_factory):
    """``dualarm export-ssp --runtime c``: the same closed loop of the standalone FMUs (``NAME-c.fmu``)."""
    return export_ssp(tmp_path_factory.mktemp("interop_ssp_c") / "dual_arm_closed_loop.ssp", fmu_dir, runtime="c")


@pytest.fixture(scope="session", params=RUNTIMES)
def runtime_ssp(request):
    """``(runtime, the export of that runtime)`` for each runtime, python then c: the tests that
    hold for both kinds of FMUs take it."""
    runtime = request.param
    return runtime, request.getfixturevalue("exported_ssp" if runtime == "python" else "exported_standalone_ssp")


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """The master's tiny FMUs (source, gain, integrator): plain pythonfmu, for Python hosts."""
    return tiny_fmus(tmp_path_factory.mktemp("interop_tiny_fmus"))
