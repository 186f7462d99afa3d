"""The monolithic reference reproduces the paper's claims (model.md section 8)."""
import math

import numpy as np
import pytest

from controller.sliding_mode import ControllerParameters
from controller.trajectory import TrajectoryParameters
from orchestration import cli, reference
from orchestration.results import read_csv
from plant import PlantParameters

BOUND = math.radians(0.5)


def _errors(run):
    return [np.abs(run.array(f"controller.e[{i}]")) for i in range(1, 5)]


@pytest.mark.parametrize("controller", ["fsmc", "smc"])
def test_every_joint_error_stays_below_half_a_degree(reference_run, controller):
    run = reference_run(controller)
    assert run.array("time")[-1] == pytest.approx(6.0) and len(run.rows) == 6001
    for i, e in enumerate(_errors(run), start=1):
        assert e.max() < BOUND, f"joint {i}: {math.degrees(e.max()):.3f} deg"


def test_fsmc_beats_smc_joint_by_joint(reference_run):
    fsmc, smc = _errors(reference_run("fsmc")), _errors(reference_run("smc"))
    for i in range(4):
        assert fsmc[i].max() < smc[i].max(), f"joint {i + 1}: max"
        assert np.sqrt(np.mean(fsmc[i] ** 2)) < np.sqrt(np.mean(smc[i] ** 2)), f"joint {i + 1}: RMS"


@pytest.mark.parametrize("controller", ["fsmc", "smc"])
def test_final_grip_forces_balance_the_weight_without_noise(reference_run, controller):
    run = reference_run(controller, noise_std=0.0)
    F1, F2 = run.array("plant.F[1]")[-1], run.array("plant.F[3]")[-1]
    p = PlantParameters()
    assert F1 + F2 == pytest.approx(p.load_mass_final * p.g / p.mu, rel=1e-3)


def test_no_visible_jump_after_the_load_change(reference_run):
    """The errors just after t = 3 s stay at the size they had just before it."""
    run = reference_run("fsmc")
    t = run.array("time")
    before, after = (t > 2.8) & (t < 3.0), (t >= 3.0) & (t < 3.2)
    for e in _errors(run):
        assert e[after].max() < 2.0 * e[before].max() + math.radians(0.01)


def test_non_chattering_and_lyapunov_decay(reference_run):
    run = reference_run("fsmc")
    t = run.array("time")
    late = t > 5.0
    for i in range(1, 5):
        u, ueq = run.array(f"controller.u[{i}]"), run.array(f"controller.u_eq[{i}]")
        assert np.abs(u - ueq)[late].max() < 0.1 * np.abs(u)[late].max() + 1.0
    for j in (1, 2):
        V = run.array(f"controller.V[{j}]")
        assert V[(t > 0.0) & (t < 0.5)].max() > 10 * V[late].max()
        assert V[(t > 2.0) & (t < 2.5)].max() > 10 * V[late].max()


def test_continuous_mode_is_near_the_sampled_one():
    """First-order closeness at h = 1 ms, SMC, noise off (model.md section 9: 2.2e-3 rad)."""
    args = (PlantParameters(noise_std=0.0), ControllerParameters(fuzzy=False), TrajectoryParameters())
    cont = reference.simulate_continuous(*args, stop=2.3)
    samp = reference.simulate_sampled(*args, stop=2.3)
    assert cont.columns == samp.columns
    np.testing.assert_array_equal(cont.array("time"), samp.array("time"))
    diff = max(np.abs(cont.array(f"plant.theta[{i}]") - samp.array(f"plant.theta[{i}]")).max() for i in range(1, 5))
    assert 1e-3 < diff < 3.5e-3


def test_cli_reference_writes_the_contract_columns(tmp_path, capsys):
    code = cli.main(["reference", "--mode", "sampled", "--controller", "smc", "--set", "plant.noise_std=0",
                     "--stop", "0.2", "--out", str(tmp_path)])
    assert code == 0
    table = read_csv(tmp_path / "reference-sampled-smc.csv")
    names = list(table)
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


def test_failed_run_still_writes_what_it_computed(tmp_path, capsys):
    """An unreachable transport circle fails at t = 2 s; the rows before it are kept."""
    code = cli.main(["reference", "--controller", "smc", "--stop", "3", "--set", "trajectory.circle_r=3",
                     "--out", str(tmp_path)])
    assert code == 2
    table = read_csv(tmp_path / "reference-sampled-smc.csv")
    assert table["time"][-1] == pytest.approx(1.999) and len(table["time"]) == 2000
