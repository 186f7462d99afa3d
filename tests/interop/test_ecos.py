"""ecos (ecospy, in this process) runs the closed loop as our master's Jacobi algorithm does.

Which algorithm: the tiny chain src -> g1 -> g2 -> int (gains computed when read) tells.
ecos's ``simulation::step`` steps every instance (set inputs, doStep, get outputs), transfers
all connections, then sets inputs and gets outputs once more on every instance. The second
pass reaches no input before the next step, so the dynamics are Jacobi's (one step of delay
per connection; on the closed loop the plant agrees bit for bit); it only refreshes the
feedthrough outputs that ecos reports, which then show the inputs set at t_k. Our Jacobi records the outputs it
read *before* setting the inputs; :class:`~interop_support.JacobiThenRefresh` (Jacobi plus that
second read) reproduces every column ecos reports.
"""
from __future__ import annotations

import numpy as np
import pytest

from interop_support import (CHAIN, COMPARED, H, OMEGA, STEPS, THETA, THETA_REF, U, JacobiThenRefresh,
                             ecos_id, ecos_structure, import_ecospy, master_result, max_difference,
                             run_ecos, tiny_chain)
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


@pytest.fixture(scope="module")
def ecos_closed_loop(ecospy, fmu_dir):
    """ecos on the closed loop built through its Python API, 6 s at 1 ms."""
    system = closed_loop(fmu_dir, "fsmc")
    with ecos_structure(ecospy, system) as structure:
        structure.add_parameter_set("closed-loop", {ecos_id(r): v for r, v in system.start_values.items()})
        return run_ecos(ecospy, COMPARED, STEPS, H, structure=structure, parameter_set="closed-loop")


def test_ecos_and_our_jacobi_agree_on_the_closed_loop_to_1e_9_rad(ecos_closed_loop, fmu_dir):
    ours = master_result(fmu_dir, "jacobi")
    assert len(ecos_closed_loop["time"]) == len(ours) == STEPS + 1
    # ecos accumulates t += h; our master computes t_k = k h (and the FMUs keep their own k h)
    np.testing.assert_allclose(ecos_closed_loop["time"], ours["time"], rtol=0, atol=1e-11)
    theta = max_difference(ecos_closed_loop, ours, THETA + OMEGA + THETA_REF)
    assert max(theta[n] for n in THETA) <= 1e-9, theta  # measured: 0 (bit for bit)
    assert max(theta.values()) <= 1e-9, theta
    # the torques ecos reports are the refreshed ones, not those the plant received
    assert max(max_difference(ecos_closed_loop, ours, U).values()) > 1.0


def test_ecos_closed_loop_is_not_our_gauss_seidel(ecos_closed_loop, fmu_dir):
    """The agreement above discriminates: Gauss-Seidel (no delay in u) differs by ~1e-4 rad."""
    difference = max_difference(ecos_closed_loop, master_result(fmu_dir, "gauss-seidel"), THETA)
    assert max(difference.values()) > 1e-5, difference


def test_the_refreshed_jacobi_reproduces_the_torques_ecos_reports(ecos_closed_loop, fmu_dir):
    refreshed = master_result(fmu_dir, JacobiThenRefresh())
    difference = max_difference(ecos_closed_loop, refreshed, COMPARED)
    assert max(difference.values()) <= 1e-9, difference


def test_ecos_runs_the_exported_ssp_like_our_jacobi(ecospy, exported_ssp, fmu_dir, tmp_path, monkeypatch):
    """From the .ssp, with its parameter set (ecos applies one only when it is named)."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # ecos leaves the extracted SSP behind there
    result = run_ecos(ecospy, COMPARED, STEPS, H, ssp_path=exported_ssp, parameter_set=PARAMETER_SET)
    ours = master_result(fmu_dir, "jacobi")
    difference = max_difference(result, ours, THETA + OMEGA + THETA_REF)
    assert max(difference.values()) <= 1e-9, difference
