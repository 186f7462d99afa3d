"""FMPy (0.3.32) and the FMI 3.0 FMUs and the standalone ones: its tools run them, its SSP runner
does not run an FMI 3.0 one.

* ``fmpy validate`` finds no problem in any of the four kinds (``NAME.fmu``, ``NAME-fmi3.fmu``,
  ``NAME-c.fmu``, ``NAME-c-fmi3.fmu``), and ``fmpy simulate NAME-fmi3.fmu --stop-time 6
  --output-interval 0.001`` (``simulate_fmu``) writes the very CSV file of ``NAME.fmu``, byte for
  byte, and so do ``NAME-c.fmu`` and ``NAME-c-fmi3.fmu`` (tests/fmus/test_fmi3_fmus.py compares
  ``simulate_fmu`` with inputs, the errors and the state);
* ``fmpy.ssp.simulation.simulate_ssp`` knows FMI 1.0 and 2.0 only: it takes every FMU that is not
  FMI 1.0 for an FMI 2.0 one (``FMU2Slave``) and stops at the first FMI 3.0 component, looking
  for ``binaries/linux64/<model>.so`` (an FMI 3.0 FMU has ``binaries/x86_64-linux/``). A closed
  loop with FMI 3.0 FMUs needs another master: ours, or ecos (test_ecos_fmi3.py).
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from fmpy.ssp.simulation import simulate_ssp

from fmus.packaging import FMUS
from fmus.packaging.names import fmu_file_name
from interop_support import H
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.master import write_ssp

pytestmark = [pytest.mark.interop, pytest.mark.slow]


def _fmpy(*args: str, cwd=None) -> subprocess.CompletedProcess:
    """The ``fmpy`` command line of this environment (``python -m fmpy.cli``)."""
    return subprocess.run([sys.executable, "-m", "fmpy.cli", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def _fmus(fmu_dir, runtime, fmi, request) -> dict[str, Path]:
    """name -> the FMU of ``runtime`` and FMI ``fmi`` in ``fmu_dir`` (built by the session's fixtures)."""
    request.getfixturevalue("fmi3_fmus" if runtime == "python" else "standalone_fmus")
    return {name: fmu_dir / fmu_file_name(name, fmi, runtime) for name in FMUS}


@pytest.mark.parametrize("runtime, fmi", [("python", 2), ("python", 3), ("c", 2), ("c", 3)],
                         ids=["python-fmi2", "python-fmi3", "c-fmi2", "c-fmi3"])
def test_fmpy_validate_finds_no_problem(fmu_dir, runtime, fmi, request):
    for name, fmu in _fmus(fmu_dir, runtime, fmi, request).items():
        done = _fmpy("validate", str(fmu))
        assert done.returncode == 0 and "No problems found." in done.stdout, (name, done.stdout + done.stderr)


def _simulate(fmu: Path, csv: Path) -> bytes:
    """``fmpy simulate FMU --stop-time 6 --output-interval 0.001 --output-file CSV``: the file's bytes."""
    done = _fmpy("simulate", str(fmu), "--stop-time", "6", "--output-interval", "0.001", "--output-file", str(csv))
    assert done.returncode == 0, (fmu.name, done.stdout + done.stderr)
    return csv.read_bytes()


@pytest.fixture(scope="module")
def fmi2_csv(fmu_dir, tmp_path_factory):
    """name -> ``fmpy simulate`` of the pythonfmu FMI 2.0 FMU (``NAME.fmu``): the reference file."""
    folder = tmp_path_factory.mktemp("fmpy_simulate")
    return {name: _simulate(fmu_dir / f"{name}.fmu", folder / f"{name}.csv") for name in FMUS}


@pytest.mark.parametrize("runtime, fmi", [("python", 3), ("c", 2), ("c", 3)], ids=["python-fmi3", "c-fmi2", "c-fmi3"])
def test_fmpy_simulate_writes_the_csv_of_the_pythonfmu_fmi2_fmu(fmi2_csv, fmu_dir, tmp_path, runtime, fmi, request):
    """One FMU, inputs at their start values, 6 s at the 1 ms communication step: the same file."""
    for name, fmu in _fmus(fmu_dir, runtime, fmi, request).items():
        text = _simulate(fmu, tmp_path / f"{fmu.stem}.csv")
        assert text == fmi2_csv[name], name
        assert len(text.splitlines()) == 6002, name  # the header and t = 0, 0.001, ..., 6


@pytest.mark.parametrize("runtime", ["python", "c"])
@pytest.mark.parametrize("fmi, first", [(3, "LoadTrajectory"), ({"controller": 3}, "MimoFsmcController")],
                         ids=["fmi3", "mixed"])
def test_the_fmpy_ssp_runner_takes_an_fmi3_fmu_for_an_fmi2_one(fmi3_fmus, standalone_fmus, fmu_dir, tmp_path,
                                                                monkeypatch, fmi, first, runtime):
    """It fails at the first FMI 3.0 component (the SSP lists trajectory, controller, plant), a
    standalone one as a pythonfmu one."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # simulate_ssp leaves its extractions
    ssp = write_ssp(closed_loop(fmu_dir, fmi=fmi, runtime=runtime), tmp_path / "closed_loop.ssp")
    with pytest.raises(Exception, match=rf"^Cannot find shared library .+/binaries/linux64/{first}\.so\.$"):
        simulate_ssp(str(ssp), stop_time=0.01, step_size=H)
