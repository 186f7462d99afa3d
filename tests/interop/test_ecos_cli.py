"""ecos's C++ command line, a host without Python, runs the exported SSP like our Jacobi.

The command is run as a user would, without any environment variable a Python needs: only
``PATH=/usr/bin:/bin`` (where ``python3`` is Debian's, not the build's: the case in which a
plainly embedded interpreter picks the wrong standard library) and ``TMPDIR`` (only so that
the folder ecos extracts the SSP into, which it leaves behind, lands in the test's folder).

ecos's CSV holds ``std::to_string`` values, 6 decimals: the CSV is compared with our Jacobi
result at that precision (half a unit of the 6th decimal; measured: every value is our double
as ``%f`` writes it, digit for digit). The full-precision agreement is shown in process
(test_ecos.py), where ecos's values are read as doubles.
"""
from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import numpy as np
import pytest

from external import require_or_skip
from fmus.packaging import build_all, builder
from fmus.packaging.shim import PythonBinding, compile_shim, python_binding
from interop_support import H, OMEGA, THETA, THETA_REF, ecos_binary, master_result
from orchestration.dualarm.export import PARAMETER_SET
from orchestration.master import System, read_ssp, simulate, write_ssp

pytestmark = [pytest.mark.interop, pytest.mark.slow]

#: Half a unit of the 6th decimal that ecos writes, and a little for the decimal-binary rounding.
CSV_TOLERANCE = 0.5e-6 + 1e-12


@pytest.fixture(scope="module")
def ecos(tmp_path_factory):
    if python_binding() is None:  # the FMUs then need a Python host (the reason is logged)
        require_or_skip("this Python cannot be bound to an FMU (no shared libpython or no Python.h), "
                        "so the FMUs cannot run in a host without Python")
    return ecos_binary(tmp_path_factory.mktemp("ecos_bin"))


def run_ecos_cli(ecos: Path, ssp: Path, folder: Path, stop: str, *options: str) -> subprocess.CompletedProcess:
    """``ecos simulate --path SSP --stepSize 0.001 --stopTime STOP`` in ``folder``, no Python variables."""
    scratch = folder / "tmp"
    scratch.mkdir(exist_ok=True)
    return subprocess.run([str(ecos), "simulate", "--path", str(ssp), "--stepSize", "0.001",
                           "--stopTime", stop, *options],
                          cwd=folder, env={"PATH": "/usr/bin:/bin", "TMPDIR": str(scratch)},
                          capture_output=True, text=True, timeout=300)


def read_ecos_csv(path: Path) -> tuple[dict[str, np.ndarray], dict[str, list[str]]]:
    """ecos's CSV (``", "`` separated, ``instance::variable[TYPE]`` headers) as ``instance.variable``
    columns: ``(numbers, texts)``, the numeric columns parsed and every column as written."""
    with open(path, newline="") as file:
        rows = list(csv.reader(file, skipinitialspace=True))
    header = [name.rsplit("[", 1)[0].replace("::", ".", 1) if name.endswith(("[REAL]", "[INT]", "[BOOL]", "[STR]"))
              else name for name in rows[0]]
    texts = {name: [row[j] for row in rows[1:]] for j, name in enumerate(header)}
    numbers = {}
    for name, column in texts.items():
        try:
            numbers[name] = np.array([float(v) for v in column])
        except ValueError:
            pass  # a String column
    return numbers, texts


def test_the_ecos_command_line_runs_the_exported_ssp_like_our_jacobi(ecos, exported_ssp, fmu_dir, tmp_path):
    done = run_ecos_cli(ecos, exported_ssp, tmp_path, "6", "--parameterSet", PARAMETER_SET, "-l", "warn")
    assert done.returncode == 0, done.stdout + done.stderr
    table, texts = read_ecos_csv(tmp_path / f"{exported_ssp.stem}.csv")
    ours = master_result(fmu_dir, "jacobi")
    # one row after init (iteration 0, t = 0), then one per step; with --stopTime 6 the
    # accumulated time passes 6 - h/2 after 5999 steps, so the last row is t = 5.999
    iterations = table["iterations"].astype(int)
    assert np.array_equal(iterations, np.arange(len(iterations))) and iterations[-1] in (5999, 6000)
    rows = ours[: len(iterations)]
    np.testing.assert_allclose(table["time"], rows["time"], rtol=1e-5, atol=0)  # 6 significant digits
    for name in THETA + OMEGA + THETA_REF:
        difference = np.max(np.abs(table[name] - rows[name]))
        assert difference <= CSV_TOLERANCE, (name, difference)
        # measured: digit for digit our doubles as %f writes them (ecos's values are ours)
        assert texts[name] == [f"{value:.6f}" for value in rows[name]], name
    # the parameter set was applied (ecos applies none unless it is named)
    assert np.all(table["controller.fuzzy"] == 1.0)
    assert np.all(table["plant.noise_std"] == 1.0)


def _trajectory_ssp(fmu: Path, path: Path) -> Path:
    system = System("trajectory_only")
    system.add_instance("trajectory", fmu)
    write_ssp(system, path)
    return path


def test_without_the_shim_a_pythonfmu_fmu_crashes_the_command_line(ecos, fmu_dir, tmp_path, monkeypatch):
    """Why the shim exists: pythonfmu's own library cannot load without Python; ecos segfaults."""
    monkeypatch.setattr(builder, "compile_shim", lambda *args, **kwargs: None)
    plain = build_all(tmp_path / "plain", ["LoadTrajectory"])["LoadTrajectory"]
    done = run_ecos_cli(ecos, _trajectory_ssp(plain, tmp_path / "plain.ssp"), tmp_path, "0.02")
    assert done.returncode != 0  # 139 (SIGSEGV) with ecos 0.7.2
    shimmed = _trajectory_ssp(fmu_dir / "LoadTrajectory.fmu", tmp_path / "shimmed.ssp")
    done = run_ecos_cli(ecos, shimmed, tmp_path, "0.02")
    assert done.returncode == 0, done.stdout + done.stderr
    table, _ = read_ecos_csv(tmp_path / "shimmed.csv")
    ours = simulate(read_ssp(shimmed), 0.02, step=H, progress=False)
    for name in THETA_REF:
        assert np.max(np.abs(table[name] - ours[name][: len(table[name])])) <= CSV_TOLERANCE


def test_an_fmu_whose_python_environment_is_gone_says_so(ecos, tmp_path, monkeypatch):
    """ecos goes on with a failed instance (exit code 0, zeros) and shows FMU messages only
    with ``-l debug``; the shim also writes the reason to stderr."""
    binding = python_binding()
    gone = PythonBinding(binding.libpython, str(tmp_path / "moved-venv" / "bin" / "python"), binding.include)
    monkeypatch.setattr(builder, "compile_shim", lambda declared: compile_shim(declared, gone))
    fmu = build_all(tmp_path / "gone", ["LoadTrajectory"])["LoadTrajectory"]
    done = run_ecos_cli(ecos, _trajectory_ssp(fmu, tmp_path / "gone.ssp"), tmp_path, "0.02", "-l", "debug")
    message = f"the Python environment this FMU was built with is gone: {gone.executable}"
    assert message in done.stderr
    assert message in done.stdout  # ecos's debug log of the fmi2Instantiate message
