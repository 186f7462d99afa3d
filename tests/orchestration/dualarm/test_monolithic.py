"""The monolithic reference reproduces the paper's claims (docs/model.md)."""
import numpy as np
import pytest

import claims
from controller.sliding_mode import ControllerParameters
from controller.trajectory import TrajectoryParameters
from orchestration.dualarm import cli, monolithic
from orchestration.master import read_csv
from plant.parameters import PlantParameters


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["fsmc", "smc"])
def test_every_joint_error_stays_below_half_a_degree(reference_run, controller):
    run = reference_run(controller)
    claims.check_default_grid(run)
    claims.check_errors_below_half_a_degree(run)


@pytest.mark.slow
def test_fsmc_beats_smc_joint_by_joint(reference_run):
    claims.check_fsmc_beats_smc(reference_run("fsmc"), reference_run("smc"))


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["fsmc", "smc"])
def test_final_grip_forces_balance_the_weight_without_noise(reference_run, controller):
    claims.check_grip_forces_balance_the_weight(reference_run(controller, noise_std=0.0))


@pytest.mark.slow
def test_no_visible_jump_after_the_load_change(reference_run):
    """The errors just after t = 3 s stay at the size they had just before it."""
    claims.check_no_visible_jump_after_the_load_change(reference_run("fsmc"))


@pytest.mark.slow
def test_non_chattering_and_lyapunov_decay(reference_run):
    claims.check_non_chattering_and_lyapunov_decay(reference_run("fsmc"))


@pytest.mark.slow
def test_continuous_mode_is_near_the_sampled_one():
    """First-order closeness at h = 1 ms, SMC, noise off (docs/model.md: 2.2e-3 rad)."""
    args = (PlantParameters(noise_std=0.0), ControllerParameters(fuzzy=False), TrajectoryParameters())
    cont = monolithic.simulate_continuous(*args, stop=2.3)
    samp = monolithic.simulate_sampled(*args, stop=2.3)
    assert cont.dtype == samp.dtype
    np.testing.assert_array_equal(cont["time"], samp["time"])
    diff = max(np.abs(cont[f"plant.theta[{i}]"] - samp[f"plant.theta[{i}]"]).max() for i in range(1, 5))
    assert 1e-3 < diff < 3.5e-3


@pytest.mark.slow
def test_the_result_is_the_recorders_type_and_a_failure_keeps_the_rows():
    """A structured array (``time``, then the FMU output names; grip a bool) like the
    co-simulation recorder's; with a recorder given, what was computed before a failure."""
    recorder = monolithic.RowRecorder()
    with pytest.raises(ValueError, match="cannot reach"):
        monolithic.simulate_sampled(PlantParameters(), ControllerParameters(), TrajectoryParameters(circle_r=3.0),
                                    stop=2.1, recorder=recorder)
    result = recorder.result()
    assert result.dtype.names[0] == "time" and result.dtype["trajectory.grip"] == np.bool_
    assert len(result) == 2000 and result["time"][-1] == pytest.approx(1.999)
    assert not result["trajectory.grip"].any()


def test_cli_reference_writes_the_contract_columns(tmp_path, capsys):
    code = cli.main(["reference", "--mode", "sampled", "--controller", "smc", "--set", "plant.noise_std=0",
                     "--stop", "0.2", "--out", str(tmp_path)])
    assert code == 0
    table = read_csv(tmp_path / "reference-sampled-smc.csv")
    names = table.dtype.names
    assert names[0] == "time" and len(table["time"]) == 201
    for name in ("plant.theta[1]", "plant.omega[4]", "plant.F[3]", "plant.Td[2]", "plant.grasp_error",
                 "controller.u[1]", "controller.u_eq[4]", "controller.sigma[2]", "controller.lambda[3]",
                 "controller.Gamma[1]", "controller.e[4]", "controller.V[2]", "controller.Vdot[1]",
                 "trajectory.theta_ref[3]", "trajectory.omega_ref[1]", "trajectory.grip", "trajectory.load_x_ref"):
        assert name in names
    assert np.all(table["plant.Td[1]"] == 0.0)
    assert np.all(table["controller.lambda[1]"] == 1.0)   # SMC's fixed slope


@pytest.mark.parametrize("option,message", [
    ("plant.m[2]=0", "m[2] must be positive"),
    ("plant.mu=-1", "mu must be positive"),
    ("controller.T_filter=0", "T_filter must be positive"),
    ("trajectory.circle_r=3", "cannot reach"),
    ("plant.nonsense=1", "no parameter 'nonsense'"),
    ("robot.m[1]=1", "unknown instance"),
    ("plant.m=1", "is a vector"),
])
def test_cli_rejects_bad_settings_with_a_clear_message(tmp_path, capsys, option, message):
    code = cli.main(["reference", "--controller", "smc", "--stop", "2.5", "--set", option, "--out", str(tmp_path)])
    assert code == 2
    assert message in capsys.readouterr().err


@pytest.mark.slow
def test_failed_run_still_writes_what_it_computed(tmp_path, capsys):
    """An unreachable transport circle fails at t = 2 s; the rows before it are kept."""
    code = cli.main(["reference", "--controller", "smc", "--stop", "3", "--set", "trajectory.circle_r=3",
                     "--out", str(tmp_path)])
    assert code == 2
    table = read_csv(tmp_path / "reference-sampled-smc.partial.csv")
    assert table["time"][-1] == pytest.approx(1.999) and len(table["time"]) == 2000
    assert not (tmp_path / "reference-sampled-smc.csv").exists()
    assert "the 2000 rows computed are in" in capsys.readouterr().err


def test_a_diverging_reference_fails_rather_than_shrinking_its_step_for_ever():
    """`dualarm reference --stop 1 --step 0.05` (the plant diverging under a 20 Hz controller)
    hung in DOP853, whose error of a NaN state rejects every step: the right-hand side now
    refuses a state or derivative that is not finite, as the plant FMU does."""
    from scipy.integrate import solve_ivp

    from plant.model import NonFiniteStateError

    growing = monolithic._finite(lambda t, y: y if t < 0.5 else y * np.nan)   # NaN from t = 0.5 on
    with pytest.raises(NonFiniteStateError, match=r"not finite at t = [0-9.]+ \(the closed loop diverged\)"):
        solve_ivp(growing, (0.0, 2.0), [1.0], method="DOP853", rtol=1e-12, atol=1e-12)
    finite = solve_ivp(monolithic._finite(lambda t, y: -y), (0.0, 1.0), [1.0], method="DOP853")
    assert finite.success
