"""The co-simulation of the three FMUs is right: it equals the monolithic sampled-data loop,
converges to the continuous loop at first order, and reproduces the paper's claims.

The runs are cached for the session (``tests/conftest.py``: ``cosimulation``,
``reference_run``), so the claims and the exactness tests share the 6 s runs at h = 1 ms.
"""
from __future__ import annotations

import numpy as np
import pytest

import claims
from controller.sliding_mode import ControllerParameters
from controller.trajectory import TrajectoryParameters
from orchestration.dualarm import cli, monolithic
from orchestration.master import read_csv
from plant.parameters import PlantParameters

pytestmark = pytest.mark.slow   # 6 s co-simulations and references, shared through the session cache

CONTROLLERS = ["fsmc", "smc"]
THETA = [f"plant.theta[{i}]" for i in range(1, 5)]
U = [f"controller.u[{i}]" for i in range(1, 5)]


def _max_difference(a, b, names) -> float:
    return max(float(np.abs(claims.column(a, n) - claims.column(b, n)).max()) for n in names)


# --------------------------------------------------------------------------- exactness
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_gauss_seidel_equals_the_sampled_reference(cosimulation, reference_run, controller):
    """Default scenario (6 s, h = 1 ms, noise on): the master's Gauss-Seidel loop of the FMUs is
    the sampled-data loop of the monolithic reference, to the plant integrator's accuracy
    (the FMU's RK4 against the reference's tight DOP853; measured: theta 1.1e-9 rad (FSMC),
    1.3e-9 rad (SMC); u 1.0e-4 N m, 1.2e-4 N m)."""
    cosim, ref = cosimulation(controller), reference_run(controller)
    # the same communication points, both computed as t0 + k h: compare row by row
    np.testing.assert_array_equal(claims.column(cosim, "time"), claims.column(ref, "time"))
    assert _max_difference(cosim, ref, THETA) <= 1e-6
    assert _max_difference(cosim, ref, U) <= 1e-3


def test_cosimulation_and_reference_record_the_same_columns(cosimulation, reference_run):
    """The two results (and result files) compare column by column: the same names and types (by
    name: the co-simulation orders its columns by instance as the system lists them, the
    reference plant first)."""
    cosim, ref = cosimulation("fsmc"), reference_run("fsmc")
    names = list(cosim.dtype.names)
    assert names[0] == "time" and len(set(names)) == len(names)
    assert set(names) == set(ref.dtype.names)
    assert {n: cosim.dtype[n] for n in names} == {n: ref.dtype[n] for n in names}


# --------------------------------------------------------------------------- convergence
STOP = 2.5
STEPS = (2e-3, 1e-3, 5e-4, 2.5e-4)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_gauss_seidel_converges_to_the_continuous_loop_at_first_order(cosimulation, controller):
    """Noise off, 0 to 2.5 s: the max angle error against the continuous reference decreases
    monotonically as h halves, with an observed order near 1 (docs/model.md).

    Measured (max over the four joints and over each run's own grid, rad):

    ========  =========  =========  =========  =========  ===============  =========
    h [ms]    2          1          0.5        0.25       pairwise orders  LSQ fit
    ========  =========  =========  =========  =========  ===============  =========
    MIMO-FSMC 3.664e-3   1.379e-3   6.202e-4   3.007e-4   1.41 1.15 1.04   1.197
    SMC       4.894e-3   2.219e-3   1.048e-3   5.083e-4   1.14 1.08 1.04   1.088
    ========  =========  =========  =========  =========  ===============  =========

    The least-squares slope of log(err) on log(h) over all four h must lie in [0.8, 1.2] (the
    issue's criterion). The coarsest pair is not yet asymptotic (MIMO-FSMC: 1.41, as on the
    independent implementation of the same equations), which pulls the fit up to 1.197, near the upper
    bound; so the asymptotic order is also asserted on its own: each of the two finer pairs
    (1 -> 0.5 ms, 0.5 -> 0.25 ms) must lie in [0.8, 1.2].

    The continuous reference is sampled on the finest grid (0.25 ms); a run at h is compared
    on its own communication points t = k h, which are every (h / 0.25 ms)-th reference row
    (matched by index, and checked to be the same times).
    """
    params = (PlantParameters(noise_std=0.0), ControllerParameters(fuzzy=controller == "fsmc"),
              TrajectoryParameters())
    continuous = monolithic.simulate_continuous(*params, stop=STOP, step=STEPS[-1])
    t_ref = continuous["time"]
    theta_ref = np.column_stack([continuous[n] for n in THETA])
    errors = []
    for h in STEPS:
        run = cosimulation(controller, noise_std=0.0, stop=STOP, step=h)
        stride = round(h / STEPS[-1])
        rows = np.arange(len(run)) * stride
        assert rows[-1] == len(t_ref) - 1, f"h = {h}: the grids do not end together"
        np.testing.assert_allclose(run["time"], t_ref[rows], rtol=0, atol=1e-12)
        theta = np.column_stack([run[n] for n in THETA])
        errors.append(float(np.abs(theta - theta_ref[rows]).max()))
    errors = np.array(errors)
    pairwise = np.log2(errors[:-1] / errors[1:])
    fit = np.polyfit(np.log(STEPS), np.log(errors), 1)[0]
    report = f"errors {errors}, pairwise orders {pairwise}, least-squares order {fit:.3f}"
    assert np.all(np.diff(errors) < 0), report
    assert 0.8 <= fit <= 1.2, report
    assert np.all((0.8 <= pairwise[1:]) & (pairwise[1:] <= 1.2)), report
    assert errors[-1] < 1e-3, report  # it converges to the continuous loop, not elsewhere


# --------------------------------------------------------------------------- the paper's claims
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_joint_error_stays_below_half_a_degree(cosimulation, controller):
    run = cosimulation(controller)
    claims.check_default_grid(run)
    claims.check_errors_below_half_a_degree(run)


def test_fsmc_beats_smc_joint_by_joint(cosimulation):
    claims.check_fsmc_beats_smc(cosimulation("fsmc"), cosimulation("smc"))


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_no_visible_jump_after_the_load_change(cosimulation, controller):
    claims.check_no_visible_jump_after_the_load_change(cosimulation(controller))


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_final_grip_forces_balance_the_weight_without_noise(cosimulation, controller):
    claims.check_grip_forces_balance_the_weight(cosimulation(controller, noise_std=0.0))


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_non_chattering_and_lyapunov_decay(cosimulation, controller):
    claims.check_non_chattering_and_lyapunov_decay(cosimulation(controller))


# --------------------------------------------------------------------------- the command line
FIGURES = ["fig05_load_and_noise", "fig06_tip_paths", "fig07_angles", "fig08_tracking_errors",
           "fig09_forces", "fig10_torques", "fig11_lambda_gamma", "fig12_lyapunov"]


def test_dualarm_simulate_builds_cosimulates_both_and_writes_the_figures(tmp_path, capsys):
    """The README's main command (``make demo``), shortened: no --fmus, so it builds them."""
    code = cli.main(["simulate", "--controller", "both", "--stop", "0.2", "--set", "plant.noise_std=0",
                     "--set", "controller.lambda_smc=2", "--out", str(tmp_path)])
    assert code == 0, capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "fmus").iterdir()) == [
        "DualArmPlant.fmu", "LoadTrajectory.fmu", "MimoFsmcController.fmu"]
    for controller in CONTROLLERS:
        table = read_csv(tmp_path / f"{controller}.csv")
        assert table.dtype.names[0] == "time" and len(table["time"]) == 201
        assert np.all(table["plant.Td[1]"] == 0.0)  # --set reached the plant FMU
    assert np.all(read_csv(tmp_path / "smc.csv")["controller.lambda[1]"] == 2.0)
    for name in FIGURES:
        assert (tmp_path / f"{name}.png").stat().st_size > 0
    out = capsys.readouterr().out
    assert "fsmc:" in out and "smc:" in out and "real-time factor" in out
    assert out.count("the load is not held at t = 0.2 s") == 2   # ended before the grip: no force balance


def test_a_failed_simulation_keeps_the_rows_before_the_failure(fmu_dir, tmp_path, capsys):
    """An unreachable transport circle makes the trajectory FMU fail at t = 2 s."""
    code = cli.main(["simulate", "--controller", "smc", "--fmus", str(fmu_dir), "--stop", "2.5",
                     "--set", "trajectory.circle_r=3", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "trajectory" in err and "cannot reach" in err and "t = 2.0" in err
    assert "the 2000 rows computed are in" in err and not (tmp_path / "smc.csv").exists()
    table = read_csv(tmp_path / "smc.partial.csv")
    assert len(table["time"]) == 2000 and table["time"][-1] == pytest.approx(1.999)
