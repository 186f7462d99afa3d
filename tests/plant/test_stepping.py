"""The plant's step function (what the plant FMU calls) and the noise (model.md section 5)."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from plant import DualArmModel, NoiseTorque, PlantParameters, PlantSimulator
from plant.model import NonFiniteStateError
from controller.sliding_mode import ControllerParameters
from controller.trajectory import TrajectoryParameters
from orchestration import reference


def test_noise_rows_are_the_default_rng_stream_scaled():
    noise = NoiseTorque(std=1.0, period=1e-3, seed=1)
    stream = np.random.default_rng(1).standard_normal((10000, 4))
    for j in (0, 1, 4095, 4096, 9999):
        assert noise.row(j) == tuple(stream[j])
    scaled = NoiseTorque(std=2.5, period=1e-3, seed=1)
    assert scaled.row(7) == tuple(2.5 * stream[7])


def test_noise_rows_do_not_depend_on_chunking():
    rng = np.random.default_rng(1)
    chunks = np.vstack([rng.standard_normal((n, 4)) for n in (3, 1000, 17, 5000)])
    np.testing.assert_array_equal(chunks, np.random.default_rng(1).standard_normal((6020, 4)))


def test_noise_interval_index_tolerates_rounded_communication_points():
    noise = NoiseTorque(std=1.0, period=1e-3, seed=1)
    bad = [k for k in range(1, 7000) if math.floor(k * 1e-3 / 1e-3) != k]   # what a bare floor gets wrong
    assert bad, "expected some k where floor(k h / P) != k"
    for k in bad:
        assert noise.index(k * 1e-3) == k
        assert noise.at(k * 1e-3) == noise.row(k)
    assert noise.index(0.0125) == 12 and noise.index(0.0005) == 0


def test_noise_off_is_zero_and_bad_settings_raise():
    assert NoiseTorque(0.0, 1e-3, 1).at(1.234) == (0.0,) * 4
    with pytest.raises(ValueError, match="noise_period"):
        NoiseTorque(1.0, 0.0, 1)
    with pytest.raises(ValueError, match="noise_std"):
        NoiseTorque(float("nan"), 1e-3, 1)


def test_step_is_split_at_noise_boundaries_and_the_mass_change():
    model = DualArmModel(PlantParameters(noise_period=1e-3, load_mass_change_time=3.0015))
    assert model.segments(0.0, 1e-3) == [(0.0, 1e-3)]
    assert model.segments(0.9995e-3, 0.5e-3) == [(0.9995e-3, 1e-3), (1e-3, 1.4995e-3)]
    pieces = model.segments(3.0, 2.5e-3)
    starts = [a for a, _ in pieces]
    assert starts == pytest.approx([3.0, 3.001, 3.0015, 3.002])
    # a boundary that coincides with a rounded communication point is not a piece
    assert len(model.segments(3 * 0.001, 0.001)) == 1


def _tight_step(model, t, x, u, grip, h):
    def integrate(x, tau, mass, a, b):
        sol = solve_ivp(lambda _, y: model.derivative(y, tau, mass), (a, b), np.array(x),
                        method="DOP853", rtol=1e-12, atol=1e-13)
        return sol.y[:, -1]
    return model.step(t, x, u, grip, h, integrate)


@pytest.mark.parametrize("h", [1e-3, 2.5e-3, 0.4e-3])
def test_rk4_step_matches_a_tight_integration_open_loop(h):
    """Local error of one step, held torque and noise, load not held (no implicit solve)."""
    params = PlantParameters(theta_start=(-0.3, 2.2, 3.4, -2.2), omega_start=(0.2, -0.1, 0.1, 0.3),
                             noise_std=5.0)
    model = DualArmModel(params)
    x_ref = model.initial_state()
    u = (30.0, 10.0, -25.0, -12.0)
    worst = np.zeros(8)
    for k in range(int(round(0.05 / h))):
        x_rk, _ = model.step(k * h, x_ref, u, False, h)
        x_ref, _ = _tight_step(model, k * h, x_ref, u, False, h)
        worst = np.maximum(worst, np.abs(np.subtract(x_rk, x_ref)))
    # the viscous friction (b / M ~ 400 1/s) dominates RK4's error on the rates
    assert worst[:4].max() < 1e-10       # rad per step
    assert worst[4:].max() < 2e-8        # rad/s per step


def test_rk4_plant_in_the_closed_loop_matches_the_tight_reference():
    """SMC, noise on, 0 to 3.5 s (grip at 2 s, mass step at 3 s), h = 1 ms.

    model.md section 9: one RK4 substep per 1 ms gives 3.9e-7 rad, two 2.2e-8 rad;
    the default substep of 0.25 ms must stay well inside the 1e-6 rad the
    co-simulation is held to.
    """
    plant, ctl, traj = PlantParameters(), ControllerParameters(fuzzy=False), TrajectoryParameters()
    tight = reference.simulate_sampled(plant, ctl, traj, stop=3.5, step=1e-3)
    rk4 = reference.simulate_sampled(plant, ctl, traj, stop=3.5, step=1e-3, plant_integrator="rk4")
    for i in range(1, 5):
        assert np.abs(tight.array(f"plant.theta[{i}]") - rk4.array(f"plant.theta[{i}]")).max() < 2e-8
        assert np.abs(tight.array(f"controller.u[{i}]") - rk4.array(f"controller.u[{i}]")).max() < 1e-4


def test_bad_step_size_and_non_finite_input_raise():
    model = DualArmModel(PlantParameters())
    x = model.initial_state()
    for h in (0.0, -1e-3, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="step size"):
            model.step(0.0, x, (0.0,) * 4, False, h)
    with pytest.raises(NonFiniteStateError, match="non-finite at t="):
        model.step(0.0, x, (float("nan"), 0.0, 0.0, 0.0), False, 1e-3)


def test_simulator_outputs_forces_left_limit_and_load_position():
    params = PlantParameters(noise_std=0.0)
    sim = PlantSimulator(DualArmModel(params))
    out = sim.outputs()
    assert out.F == (0.0,) * 4 and out.load == (params.load_start_x, params.load_start_y)
    assert out.grasp_error == 0.0 and out.load_mass == params.load_mass_initial
    sim.step((0.0,) * 4, True, 1e-3)
    out = sim.outputs()
    assert out.F[0] > 0 and out.F[2] > 0
    assert out.load == pytest.approx(((out.tip1[0] + out.tip2[0]) / 2, (out.tip1[1] + out.tip2[1]) / 2))
    held_at = out.load
    sim.step((0.0,) * 4, False, 1e-3)     # released: the load stays where it was left
    assert sim.outputs().load == held_at and sim.outputs().F == (0.0,) * 4


@pytest.mark.parametrize("field,value", [("m", (1.5, 0.0, 1.5, 1.5)), ("L", (1.2, 1.2, -1.0, 1.2)),
                                         ("mu", 0.0), ("noise_period", -1e-3), ("max_substep", 0.0),
                                         ("load_mass_final", -2.0), ("d1", float("nan")), ("noise_seed", -1)])
def test_invalid_plant_parameters_name_the_parameter(field, value):
    with pytest.raises(ValueError, match=field.split("_")[0]):
        PlantParameters(**{field: value})
