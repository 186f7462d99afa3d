"""FMPy (0.3.32) and the FMI 3.0 FMUs: its tools run them, its SSP runner does not.

* ``fmpy validate NAME-fmi3.fmu`` finds no problem, and ``fmpy simulate NAME-fmi3.fmu --stop-time
  6 --output-interval 0.001`` writes the very CSV file of the FMI 2.0 twin, byte for byte
  (tests/fmus/test_fmi3_fmus.py compares ``simulate_fmu`` with inputs, the errors and the state);
* ``fmpy.ssp.simulation.simulate_ssp`` knows FMI 1.0 and 2.0 only: it takes every FMU that is not
  FMI 1.0 for an FMI 2.0 one (``FMU2Slave``) and stops at the first FMI 3.0 component, looking
  for ``binaries/linux64/<model>.so`` (an FMI 3.0 FMU has ``binaries/x86_64-linux/``). A closed
  loop with FMI 3.0 FMUs needs another master: ours, or ecos (test_ecos_fmi3.py).
"""
from __future__ import annotations

import subprocess
import sys
import tempfile

import pytest
from fmpy.ssp.simulation import simulate_ssp

from fmus.packaging import FMUS
from interop_support import H
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.master import write_ssp

pytestmark = [pytest.mark.interop, pytest.mark.slow]


def _fmpy(*args: str, cwd=None) -> subprocess.CompletedProcess:
    """The ``fmpy`` command line of this environment (``python -m fmpy.cli``)."""
    return subprocess.run([sys.executable, "-m", "fmpy.cli", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_fmpy_validate_finds_no_problem_in_the_fmi3_fmus(fmi3_fmus):
    for name in FMUS:
        done = _fmpy("validate", str(fmi3_fmus[name]))
        assert done.returncode == 0 and "No problems found." in done.stdout, (name, done.stdout + done.stderr)


def test_fmpy_simulate_writes_the_csv_of_the_fmi2_twin(fmi3_fmus, fmu_dir, tmp_path):
    """One FMU, inputs at their start values, 6 s at the 1 ms communication step."""
    for name in FMUS:
        files = {}
        for fmi, fmu in ((2, fmu_dir / f"{name}.fmu"), (3, fmi3_fmus[name])):
            files[fmi] = tmp_path / f"{name}-{fmi}.csv"
            done = _fmpy("simulate", str(fmu), "--stop-time", "6", "--output-interval", "0.001",
                         "--output-file", str(files[fmi]))
            assert done.returncode == 0, (name, fmi, done.stdout + done.stderr)
        text = files[3].read_bytes()
        assert text == files[2].read_bytes(), name
        assert len(text.splitlines()) == 6002, name  # the header and t = 0, 0.001, ..., 6


@pytest.mark.parametrize("fmi, first", [(3, "LoadTrajectory"), ({"controller": 3}, "MimoFsmcController")],
                         ids=["fmi3", "mixed"])
def test_the_fmpy_ssp_runner_takes_an_fmi3_fmu_for_an_fmi2_one(fmi3_fmus, fmu_dir, tmp_path, monkeypatch,
                                                                fmi, first):
    """It fails at the first FMI 3.0 component (the SSP lists trajectory, controller, plant)."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # simulate_ssp leaves its extractions
    ssp = write_ssp(closed_loop(fmu_dir, fmi=fmi), tmp_path / "closed_loop.ssp")
    with pytest.raises(Exception, match=rf"^Cannot find shared library .+/binaries/linux64/{first}\.so\.$"):
        simulate_ssp(str(ssp), stop_time=0.01, step_size=H)
