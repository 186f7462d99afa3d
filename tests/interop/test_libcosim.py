"""libcosim (libcosimpy 0.0.6: the Open Simulation Platform's C++ co-simulation library with its C
API in the wheel, run in this process) steps the exported closed loop as our Jacobi does.

libcosim reads the SSP of ``dualarm export-ssp`` (``--runtime c`` or not) and applies its
parameter bindings; its fixed-step algorithm steps every simulator (in worker threads), then
transfers the outputs of all of them to the connected inputs: Jacobi, each connection one step
of delay. It reports each output as read after the step, the feedthrough ``controller.u`` too, as
our Jacobi records it (ecos reads it once more after the transfer, test_ecos.py).

It is not bit for bit at 1 ms: libcosim counts time in integer nanoseconds and passes an FMU
``t_k = k 10^6 ns / 10^9`` and ``h_k = t_{k+1} - t_k`` (``to_double_duration`` keeps t_k + h_k =
t_{k+1}), not our ``k h`` and ``h = 0.001``; the FMUs step the h they are given, so the plant's
substeps and the controller's filter see steps an ulp apart. With a step that is exact in binary
and in nanoseconds (2^-9 s = 1953125 ns) both are exact, and libcosim is our Jacobi bit for bit.

libcosim is FMI 2.0 only (its FMI Library refuses an FMI 3.0 FMU). The pythonfmu FMUs need the
build's Python, which their shim starts in a host without one; here it is already running, and
they give the standalone FMUs' numbers bit for bit.
"""
from __future__ import annotations

import numpy as np
import pytest

from fmus.packaging.names import RUNTIMES
from interop_support import (COMPARED, OMEGA, STOP, THETA, THETA_REF, U, JacobiThenRefresh, import_libcosim,
                             master_result, max_difference, reads_as, run_libcosim)
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.dualarm.export import export_ssp
from orchestration.dualarm.settings import parse_settings
from orchestration.master import simulate

pytestmark = [pytest.mark.interop, pytest.mark.slow]

MS = 1_000_000                     # libcosim's step [ns]
STEPS = 6000
#: What libcosim's nanosecond clock costs at 1 ms (measured over 6 s: theta 5.6e-14 rad, omega
#: 1.2e-12 rad/s, u 4.2e-10 N m, theta_ref 2.0e-15 rad), with margin.
BOUNDS = {THETA: 1e-12, OMEGA: 1e-10, U: 1e-8, THETA_REF: 1e-13}
MEASURED = {THETA: "5.6e-14", OMEGA: "1.2e-12", U: "4.2e-10", THETA_REF: "2.0e-15"}   # as docs/other-tools.md quotes them
BINARY_STEP_NS, BINARY_STEP = 1_953_125, 2.0 ** -9   # 1/512 s: exact in nanoseconds and in binary


@pytest.fixture(scope="module")
def libcosim():
    return import_libcosim()


@pytest.fixture(scope="module")
def libcosim_runs(libcosim, exported_ssp, exported_standalone_ssp):
    """runtime -> libcosim on that runtime's export, 6 s at 1 ms."""
    return {runtime: run_libcosim(libcosim, ssp, COMPARED, STEPS, MS)
            for runtime, ssp in (("python", exported_ssp), ("c", exported_standalone_ssp))}


def _after_steps(ours: np.ndarray) -> np.ndarray:
    """Our rows after each step (libcosim has no row of the initial values)."""
    return ours[1:]


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_libcosim_steps_the_closed_loop_as_our_jacobi_within_its_clocks_rounding(libcosim_runs, fmu_dir, runtime):
    result = libcosim_runs[runtime]
    assert np.array_equal(result["time_ns"], MS * np.arange(1, STEPS + 1))
    ours = _after_steps(master_result(fmu_dir, "jacobi", runtime=runtime))
    for names, bound in BOUNDS.items():
        difference = max_difference(result, ours, names)
        assert max(difference.values()) <= bound, difference
        assert reads_as(max(difference.values()), MEASURED[names]), (difference, MEASURED[names])
    # not bit for bit (the clock, see the module docstring), and the torques are those the plant got
    assert max(max_difference(result, ours, THETA).values()) > 0.0
    refreshed = _after_steps(master_result(fmu_dir, JacobiThenRefresh(), runtime=runtime))
    assert max(max_difference(result, refreshed, U).values()) > 1.0


def test_libcosim_is_not_our_gauss_seidel(libcosim_runs, fmu_dir):
    """The agreement above discriminates: Gauss-Seidel differs by 9.2e-5 rad."""
    difference = max_difference(libcosim_runs["c"], _after_steps(master_result(fmu_dir, "gauss-seidel", runtime="c")),
                                THETA)
    assert reads_as(max(difference.values()), "9.2e-5"), difference


def test_libcosim_runs_the_pythonfmu_fmus_bit_for_bit_as_the_standalone_ones(libcosim_runs):
    for name in ("time_ns",) + COMPARED:
        assert np.array_equal(libcosim_runs["python"][name], libcosim_runs["c"][name]), name


def test_libcosim_passes_nanosecond_times_and_steps_that_are_not_ours():
    """The cause of the rounding above: at 1 ms libcosim's t_k (k 10^6 ns / 10^9, as std::chrono
    converts) is not our k * 0.001 at 799 of the 6001 points, its h_k = t_{k+1} - t_k not 0.001 in
    5992 of the 6000 steps."""
    t = [k * MS / 1e9 for k in range(STEPS + 1)]
    assert sum(t[k] != k * 0.001 for k in range(STEPS + 1)) == 799
    assert sum(t[k + 1] - t[k] != 0.001 for k in range(STEPS)) == 5992
    steps = round(STOP / BINARY_STEP)
    assert all(k * BINARY_STEP_NS / 1e9 == k * BINARY_STEP for k in range(steps + 1))   # none at 2^-9 s


def test_with_a_step_exact_in_binary_libcosim_is_our_jacobi_bit_for_bit(libcosim, exported_standalone_ssp, fmu_dir):
    steps = round(STOP / BINARY_STEP)
    result = run_libcosim(libcosim, exported_standalone_ssp, COMPARED, steps, BINARY_STEP_NS)
    ours = simulate(closed_loop(fmu_dir, runtime="c"), STOP, step=BINARY_STEP, algorithm="jacobi",
                    variables=COMPARED, progress=False)
    assert len(result["time_ns"]) == steps == len(ours) - 1
    for name in COMPARED:
        assert np.array_equal(result[name], ours[name][1:]), (name, float(np.max(np.abs(result[name] - ours[name][1:]))))


def test_libcosim_applies_the_parameter_bindings_of_the_ssp(libcosim, standalone_fmus, fmu_dir, tmp_path):
    """Unlike FMPy's runner (test_fmpy_ssp.py), libcosim sets the values the .ssd binds: an SMC
    export without noise runs as our SMC loop without noise, not as the FSMC defaults."""
    settings = parse_settings(["plant.noise_std=0"])
    ssp = export_ssp(tmp_path / "smc.ssp", fmu_dir, controller="smc", settings=settings, runtime="c")
    steps = 200
    result = run_libcosim(libcosim, ssp, COMPARED, steps, MS)
    smc = simulate(closed_loop(fmu_dir, "smc", settings, runtime="c"), steps * 1e-3, step=1e-3, algorithm="jacobi",
                   variables=COMPARED, progress=False)
    for names, bound in BOUNDS.items():
        difference = max_difference(result, _after_steps(smc), names)
        assert max(difference.values()) <= bound, difference
    fsmc = _after_steps(master_result(fmu_dir, "jacobi", runtime="c"))[:steps]
    assert max(max_difference(result, fsmc, U).values()) > 1.0


def test_libcosim_is_fmi_2_0_only(libcosim, standalone_fmus):
    """Its FMI Library refuses an FMI 3.0 FMU when the slave is created: use the FMI 2.0 FMUs."""
    fmu = standalone_fmus["LoadTrajectory", 3]
    slave = libcosim.slave.CosimLocalSlave(str(fmu), "trajectory")
    assert not slave.ptr()
    assert libcosim.error() == f"Unsupported feature: Unsupported FMI version for FMU '{fmu}'"
