"""ecos's C++ command line, a host without Python, runs the exported SSP like our Jacobi, for the
pythonfmu FMUs (``dualarm export-ssp``) and the standalone ones (``dualarm export-ssp --runtime c``).

The command is run as a user would, without any environment variable a Python needs: only
``PATH=/usr/bin:/bin`` (where ``python3`` is Debian's, not the build's: the case in which a
plainly embedded interpreter picks the wrong standard library) and ``TMPDIR`` (only so that
the folder ecos extracts the SSP into, which it leaves behind, lands in the test's folder); no
LD_PRELOAD, no PYTHON* variable (:func:`~interop_support.run_ecos_cli`). The pythonfmu FMUs' shim
starts the build's Python there; the standalone FMUs start none: they run as well where the
shim cannot start one.

ecos's CSV holds ``std::to_string`` values, 6 decimals: the CSV is compared with our Jacobi
result at that precision (half a unit of the 6th decimal; measured: every value is our double
as ``%f`` writes it, digit for digit). The full-precision agreement is shown in process
(test_ecos.py), where ecos's values are read as doubles.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from fmus.packaging import build_all, builder
from fmus.packaging.shim import PythonBinding, compile_shim, python_binding
from interop_support import (H, OMEGA, THETA, THETA_REF, ecos_binary, master_result, read_ecos_csv,
                             require_python_binding, run_ecos_cli)
from orchestration.dualarm.export import PARAMETER_SET, export_ssp
from orchestration.master import System, read_ssp, simulate, write_ssp

pytestmark = [pytest.mark.interop, pytest.mark.slow]

#: Half a unit of the 6th decimal that ecos writes, and a little for the decimal-binary rounding.
CSV_TOLERANCE = 0.5e-6 + 1e-12


@pytest.fixture(scope="module")
def ecos(tmp_path_factory):
    return ecos_binary(tmp_path_factory.mktemp("ecos_bin"))


def _assert_csv_is_our_jacobi(table, texts, ours) -> None:
    """Every compared column of ecos's CSV is our Jacobi's double as ``%f`` writes it."""
    rows = ours[: len(table["time"])]
    np.testing.assert_allclose(table["time"], rows["time"], rtol=1e-5, atol=0)  # 6 significant digits
    for name in THETA + OMEGA + THETA_REF:
        difference = np.max(np.abs(table[name] - rows[name]))
        assert difference <= CSV_TOLERANCE, (name, difference)
        # measured: digit for digit our doubles as %f writes them (ecos's values are ours)
        assert texts[name] == [f"{value:.6f}" for value in rows[name]], name


def test_the_ecos_command_line_runs_the_exported_ssp_like_our_jacobi(ecos, runtime_ssp, fmu_dir, tmp_path):
    runtime, ssp = runtime_ssp
    if runtime == "python":
        require_python_binding()
    done = run_ecos_cli(ecos, ssp, tmp_path, "6", "--parameterSet", PARAMETER_SET, "-l", "warn")
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout == done.stderr == ""  # nothing to say at the warn level, for either runtime
    table, texts = read_ecos_csv(tmp_path / f"{ssp.stem}.csv")
    ours = master_result(fmu_dir, "jacobi", runtime=runtime)
    # one row after init (iteration 0, t = 0), then one per step; with --stopTime 6 the
    # accumulated time passes 6 - h/2 after 5999 steps, so the last row is t = 5.999
    iterations = table["iterations"].astype(int)
    assert np.array_equal(iterations, np.arange(len(iterations))) and iterations[-1] == 5999
    _assert_csv_is_our_jacobi(table, texts, ours)
    # the parameter set was applied (ecos applies none unless it is named)
    assert np.all(table["controller.fuzzy"] == 1.0)
    assert np.all(table["plant.noise_std"] == 1.0)


def test_the_command_lines_stop_time_parameter_set_and_leftovers(ecos, exported_standalone_ssp, standalone_fmus,
                                                                  fmu_dir, tmp_path):
    """docs/other-tools.md's notes on the command line, on the standalone FMUs (fast): ``--stopTime
    6.0005`` gives the row at t = 6; without ``--stopTime`` the run ends at 1 s (the SSD's
    DefaultExperiment is ignored); without ``--parameterSet`` the SSD's values are not applied;
    each run leaves the extracted SSP in ``$TMPDIR/ecos_ssp_<uuid>``."""
    runs = {}
    smc = export_ssp(tmp_path / "smc.ssp", fmu_dir, controller="smc", runtime="c")
    for key, ssp, options in (("6.0005", exported_standalone_ssp, ("--stopTime", "6.0005")),
                              ("default", exported_standalone_ssp, ()),
                              ("smc", smc, ("--stopTime", "0.02", "--parameterSet", PARAMETER_SET)),
                              ("smc-unset", smc, ("--stopTime", "0.02"))):
        folder = tmp_path / key
        folder.mkdir()
        scratch = folder / "tmp"
        scratch.mkdir()
        done = subprocess.run([str(ecos), "simulate", "--path", str(ssp), "--stepSize", "0.001", *options, "-l", "warn"],
                              cwd=folder, env={"PATH": "/usr/bin:/bin", "TMPDIR": str(scratch)}, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, done.stdout + done.stderr
        runs[key] = read_ecos_csv(folder / f"{ssp.stem}.csv")
        assert [p.name[:9] for p in scratch.iterdir()] == ["ecos_ssp_"], key
    table, texts = runs["6.0005"]
    assert table["iterations"][-1] == 6000 and texts["time"][-1] == "6"
    ours = master_result(fmu_dir, "jacobi", runtime="c")
    assert texts["plant.theta[1]"][-1] == f"{ours['plant.theta[1]'][-1]:.6f}"
    assert runs["default"][0]["time"][-1] <= 1.0 < 6.0
    assert np.all(runs["smc"][0]["controller.fuzzy"] == 0.0) and np.all(runs["smc-unset"][0]["controller.fuzzy"] == 1.0)


def _trajectory_ssp(fmu: Path, path: Path) -> Path:
    system = System("trajectory_only")
    system.add_instance("trajectory", fmu)
    write_ssp(system, path)
    return path


def test_the_standalone_fmus_run_where_no_python_can_be_started(ecos, exported_ssp, exported_standalone_ssp,
                                                                 fmu_dir, tmp_path):
    """With ``FMUS_PYTHON`` naming no interpreter, the pythonfmu FMUs' shim refuses to start one (every
    instantiation fails: a CSV of zeros, the reason on stderr); the standalone FMUs never look for a
    Python and give our Jacobi's numbers."""
    require_python_binding()
    nowhere = str(tmp_path / "no-python" / "bin" / "python3")
    runs = {}
    for runtime, ssp in (("python", exported_ssp), ("c", exported_standalone_ssp)):
        folder = tmp_path / runtime
        folder.mkdir()
        done = run_ecos_cli(ecos, ssp, folder, "0.02", "--parameterSet", PARAMETER_SET, "-l", "warn",
                            env={"FMUS_PYTHON": nowhere})
        assert done.returncode == 0, done.stdout + done.stderr   # ecos carries on with failed instances
        runs[runtime] = done, read_ecos_csv(folder / f"{ssp.stem}.csv")
    done, (table, _) = runs["python"]
    assert f"FMUS_PYTHON={nowhere} is not an executable" in done.stderr
    assert np.all(table["plant.theta[1]"] == 0.0) and np.all(table["trajectory.theta_ref[1]"] == 0.0)
    done, (table, texts) = runs["c"]
    assert done.stdout == done.stderr == ""
    assert len(table["time"]) == 20
    _assert_csv_is_our_jacobi(table, texts, master_result(fmu_dir, "jacobi", runtime="c"))


def test_without_the_shim_a_pythonfmu_fmu_crashes_the_command_line(ecos, fmu_dir, tmp_path, monkeypatch):
    """Why the shim exists: pythonfmu's own library cannot load without Python; ecos segfaults."""
    require_python_binding()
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
    require_python_binding()
    binding = python_binding()
    gone = PythonBinding(binding.libpython, str(tmp_path / "moved-venv" / "bin" / "python"), binding.include)
    monkeypatch.setattr(builder, "compile_shim", lambda declared: compile_shim(declared, gone))
    fmu = build_all(tmp_path / "gone", ["LoadTrajectory"])["LoadTrajectory"]
    done = run_ecos_cli(ecos, _trajectory_ssp(fmu, tmp_path / "gone.ssp"), tmp_path, "0.02", "-l", "debug")
    message = f"the Python environment this FMU was built with is gone: {gone.executable}"
    assert message in done.stderr
    assert message in done.stdout  # ecos's debug log of the fmi2Instantiate message
