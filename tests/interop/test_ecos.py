"""ecos (ecospy, in this process) runs the closed loop as our master's Jacobi algorithm does.

Which algorithm: the tiny chain src -> g1 -> g2 -> int (gains computed when read) tells.
ecos's ``simulation::step`` steps every instance (set inputs, doStep, get outputs), transfers
all connections, then sets inputs and gets outputs once more on every instance. The second
pass reaches no input before the next step, so the dynamics are Jacobi's (one step of delay
per connection; on the closed loop the plant agrees bit for bit); it only refreshes the
feedthrough outputs that ecos reports, which then show the inputs set at t_k. Our Jacobi records the outputs it
read *before* setting the inputs; :class:`~interop_support.JacobiThenRefresh` (Jacobi plus that
second read) reproduces every column ecos reports.

The closed loop runs on the pythonfmu FMUs and on the standalone ones (runtime c), each against
our master on the same FMUs: bit for bit in both (ecos passes h = 0.001 as it is, and each FMU
keeps its own time k h however ecos accumulates its own).
"""
from __future__ import annotations

import numpy as np
import pytest

from fmus.packaging.names import RUNTIMES
from interop_support import (CHAIN, COMPARED, H, OMEGA, STEPS, THETA, THETA_REF, U, JacobiThenRefresh,
                             ecos_id, ecos_structure, import_ecospy, master_result, max_difference,
                             reads_as, run_ecos, tiny_chain)
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.dualarm.export import PARAMETER_SET
from orchestration.master import simulate

pytestmark = [pytest.mark.interop, pytest.mark.slow]

CHAIN_H, CHAIN_STEPS = 0.1, 10
#: TinySource's clock is the master's currentCommunicationPoint plus h: ecos accumulates it
#: (t += h), our master computes k h, so the chain agrees to rounding, not bit for bit.
CHAIN_TOLERANCE = 1e-12


@pytest.fixture(scope="module")
def ecospy():
    return import_ecospy()


@pytest.fixture(scope="module")
def ecos_chain(ecospy, tiny):
    system = tiny_chain(tiny)
    with ecos_structure(ecospy, system) as structure:
        structure.add_parameter_set("chain", {"src::offset": 1.0, "g1::k": 2.0, "g2::k": 3.0})
        return run_ecos(ecospy, CHAIN, CHAIN_STEPS, CHAIN_H, structure=structure, parameter_set="chain")


def _chain(tiny, algorithm):
    return simulate(tiny_chain(tiny), CHAIN_STEPS * CHAIN_H, step=CHAIN_H, algorithm=algorithm,
                    variables=CHAIN, progress=False)


def test_ecos_steps_the_tiny_chain_with_jacobi_dynamics(ecos_chain, tiny):
    y = 1.0 + CHAIN_H * np.arange(CHAIN_STEPS + 1)
    np.testing.assert_allclose(ecos_chain["time"], CHAIN_H * np.arange(CHAIN_STEPS + 1), rtol=0, atol=1e-12)
    # the integrator sees 6*y delayed by two steps (one per feedthrough connection): Jacobi
    jacobi, gauss_seidel = _chain(tiny, "jacobi"), _chain(tiny, "gauss-seidel")
    np.testing.assert_allclose(ecos_chain["int.x"], jacobi["int.x"], rtol=0, atol=CHAIN_TOLERANCE)
    assert np.max(np.abs(ecos_chain["int.x"] - gauss_seidel["int.x"])) > 1.0
    u = 6.0 * np.concatenate([[y[0], y[0]], y[:-2]])
    np.testing.assert_allclose(ecos_chain["int.x"], np.concatenate([[0.0], np.cumsum(CHAIN_H * u[:-1])]),
                               rtol=0, atol=1e-12)
    # ecos reports the feedthrough outputs after its second pass: they show the inputs set at t_k
    np.testing.assert_allclose(ecos_chain["g1.y"], 2.0 * y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ecos_chain["g2.y"][1:], 6.0 * y[:-1], rtol=0, atol=1e-12)
    assert not np.array_equal(ecos_chain["g1.y"], jacobi["g1.y"])


def test_jacobi_with_a_second_read_reproduces_every_column_ecos_reports(ecos_chain, tiny):
    refreshed = _chain(tiny, JacobiThenRefresh())
    for name in CHAIN:
        np.testing.assert_allclose(ecos_chain[name], refreshed[name], rtol=0, atol=CHAIN_TOLERANCE,
                                   err_msg=name)


@pytest.fixture(scope="module", params=RUNTIMES)
def ecos_closed_loop(ecospy, fmu_dir, request):
    """``(runtime, ecos on the closed loop of that runtime's FMUs built through its Python API)``, 6 s at 1 ms."""
    runtime = request.param
    if runtime == "c":
        request.getfixturevalue("standalone_fmus")
    system = closed_loop(fmu_dir, "fsmc", runtime=runtime)
    with ecos_structure(ecospy, system) as structure:
        structure.add_parameter_set("closed-loop", {ecos_id(r): v for r, v in system.start_values.items()})
        return runtime, run_ecos(ecospy, COMPARED, STEPS, H, structure=structure, parameter_set="closed-loop")


def _assert_equal(a, b, names) -> None:
    for name in names:
        assert np.array_equal(a[name], b[name]), (name, float(np.max(np.abs(a[name] - b[name]))))


def test_ecos_and_our_jacobi_agree_bit_for_bit_on_the_closed_loop(ecos_closed_loop, fmu_dir):
    runtime, result = ecos_closed_loop
    ours = master_result(fmu_dir, "jacobi", runtime=runtime)
    assert len(result["time"]) == len(ours) == STEPS + 1
    # ecos accumulates t += h; our master computes t_k = k h (and the FMUs keep their own k h)
    np.testing.assert_allclose(result["time"], ours["time"], rtol=0, atol=1e-11)
    assert not np.array_equal(result["time"], ours["time"])
    assert reads_as(result["time"][-1] - 6.0, "3.4e-13")   # docs/other-tools.md, FMI 3.0's time variables
    _assert_equal(result, ours, THETA + OMEGA + THETA_REF)
    # the torques ecos reports are the refreshed ones, not those the plant received
    assert max(max_difference(result, ours, U).values()) > 1.0


def test_ecos_closed_loop_is_not_our_gauss_seidel(ecos_closed_loop, fmu_dir):
    """The agreement above discriminates: Gauss-Seidel (no delay in u) differs by 9.2e-5 rad (theta[1])."""
    runtime, result = ecos_closed_loop
    difference = max_difference(result, master_result(fmu_dir, "gauss-seidel", runtime=runtime), THETA)
    assert max(difference, key=difference.get) == "plant.theta[1]", difference
    assert reads_as(difference["plant.theta[1]"], "9.2e-5"), difference


def test_the_refreshed_jacobi_reproduces_the_torques_ecos_reports(ecos_closed_loop, fmu_dir):
    runtime, result = ecos_closed_loop
    _assert_equal(result, master_result(fmu_dir, JacobiThenRefresh(), runtime=runtime), COMPARED)


def test_ecos_runs_the_exported_ssp_like_our_jacobi(ecospy, runtime_ssp, fmu_dir, tmp_path, monkeypatch):
    """From the .ssp, with its parameter set (ecos applies one only when it is named)."""
    runtime, ssp = runtime_ssp
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # ecos leaves the extracted SSP behind there
    result = run_ecos(ecospy, COMPARED, STEPS, H, ssp_path=ssp, parameter_set=PARAMETER_SET)
    _assert_equal(result, master_result(fmu_dir, "jacobi", runtime=runtime), THETA + OMEGA + THETA_REF)
