"""The plant's step function (what the plant FMU calls) and the noise over time (docs/model.md; the
noise rows themselves: test_noise.py)."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controller.sliding_mode import ControllerParameters
from controller.trajectory import TrajectoryParameters
from orchestration.dualarm import monolithic
from plant.integrators import rk4
from plant.model import MAX_STEP_SUBSTEPS, DualArmModel, NonFiniteStateError, PlantState
from plant.noise import NoiseTorque
from plant.parameters import PlantParameters
from plant.segments import step_segments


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
    noise = NoiseTorque(1.0, 1e-3, 1)

    def segments(t, h):
        return step_segments(t, h, noise, 3.0015)

    assert segments(0.0, 1e-3) == [(0.0, 1e-3)]
    assert segments(0.9995e-3, 0.5e-3) == [(0.9995e-3, 1e-3), (1e-3, 1.4995e-3)]
    starts = [a for a, _ in segments(3.0, 2.5e-3)]
    assert starts == pytest.approx([3.0, 3.001, 3.0015, 3.002])
    # a boundary that coincides with a rounded communication point is not a piece
    assert len(segments(3 * 0.001, 0.001)) == 1


def test_rk4_threads_the_warm_start_and_takes_equal_substeps():
    calls = []

    def derivative(x, tau, mass, guess):
        calls.append(guess)
        return [tau[0] * xi for xi in x], len(calls)

    x, guess = rk4(derivative, (1.0,), 0.0, 1e-3, 2.5e-4, (-1.0,), 0.0, guess="start")
    assert calls == ["start", *range(1, 16)] and guess == 16    # 4 substeps, 4 stages each
    assert x[0] == pytest.approx(math.exp(-1e-3), rel=1e-14)


def _tight_step(model, t, state, u, grip, h):
    def integrate(x, tau, mass, a, b, guess):
        sol = solve_ivp(lambda _, y: model.derivative(y, tau, mass)[0], (a, b), np.array(x),
                        method="DOP853", rtol=1e-12, atol=1e-13)
        return sol.y[:, -1], None
    return model.step(t, state, u, grip, h, integrate)


@pytest.mark.parametrize("h", [1e-3, 2.5e-3, 0.4e-3])
def test_rk4_step_matches_a_tight_integration_open_loop(h):
    """Local error of one step, held torque and noise, load not held (no implicit solve)."""
    params = PlantParameters(theta_start=(-0.3, 2.2, 3.4, -2.2), omega_start=(0.2, -0.1, 0.1, 0.3),
                             noise_std=5.0)
    model = DualArmModel(params)
    state = model.initial_state()
    u = (30.0, 10.0, -25.0, -12.0)
    worst = np.zeros(8)
    for k in range(int(round(0.05 / h))):
        x_rk = model.step(k * h, state, u, False, h).x
        state = _tight_step(model, k * h, state, u, False, h)
        worst = np.maximum(worst, np.abs(np.subtract(x_rk, state.x)))
    # the viscous friction (b / M ~ 400 1/s) dominates RK4's error on the rates
    assert worst[:4].max() < 1e-10       # rad per step
    assert worst[4:].max() < 2e-8        # rad/s per step


@pytest.mark.slow
def test_rk4_plant_in_the_closed_loop_matches_the_tight_reference():
    """SMC, noise on, 0 to 3.5 s (grip at 2 s, mass step at 3 s), h = 1 ms.

    docs/model.md: one RK4 substep per 1 ms gives 3.9e-7 rad, two 2.2e-8 rad;
    the default substep of 0.25 ms must stay well inside the 1e-6 rad the
    co-simulation is held to.
    """
    plant, ctl, traj = PlantParameters(), ControllerParameters(fuzzy=False), TrajectoryParameters()
    tight = monolithic.simulate_sampled(plant, ctl, traj, stop=3.5, step=1e-3)
    stepped = monolithic.simulate_sampled(plant, ctl, traj, stop=3.5, step=1e-3, plant_integrator="rk4")
    for i in range(1, 5):
        assert np.abs(tight[f"plant.theta[{i}]"] - stepped[f"plant.theta[{i}]"]).max() < 2e-8
        assert np.abs(tight[f"controller.u[{i}]"] - stepped[f"controller.u[{i}]"]).max() < 1e-4


def test_bad_step_size_and_non_finite_input_raise():
    model = DualArmModel(PlantParameters())
    state = model.initial_state()
    for h in (0.0, -1e-3, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="step size"):
            model.step(0.0, state, (0.0,) * 4, False, h)
    with pytest.raises(NonFiniteStateError, match="non-finite at t="):
        model.step(0.0, state, (float("nan"), 0.0, 0.0, 0.0), False, 1e-3)


def test_a_step_takes_at_most_a_million_substeps():
    """The limit counts the longer of the step over max_substep and over the noise period (each
    noise interval is a piece of its own): a step of one ulp more than a million is refused."""
    model = DualArmModel(PlantParameters(noise_std=0.0, max_substep=1e-9))
    state = model.initial_state()
    with pytest.raises(ValueError, match=r"^a step of 0.0010000000000000002 s would take 1000000.0000000002 RK4 "
                                         r"substeps \(of at most max_substep = 1e-09 s, .*more than the 1000000"):
        model.step(0.0, state, (0.0,) * 4, False, math.nextafter(1e-3, 1.0))
    noisy = DualArmModel(PlantParameters(noise_period=1e-9, max_substep=1.0))
    with pytest.raises(ValueError, match="noise_period = 1e-09 s while noise_std > 0"):
        noisy.step(0.0, state, (0.0,) * 4, False, 2e-3)
    assert DualArmModel(PlantParameters(noise_std=0.0, noise_period=1e-9)).step(0.0, state, (0.0,) * 4, False, 2e-3)
    assert MAX_STEP_SUBSTEPS == 1_000_000


def test_outputs_forces_left_limit_and_load_position():
    params = PlantParameters(noise_std=0.0)
    model = DualArmModel(params)
    state = model.initial_state()
    out = model.outputs(0.0, state)
    assert out.F == (0.0,) * 4 and out.load == (params.load_start_x, params.load_start_y)
    assert out.grasp_error == 0.0 and out.load_mass == params.load_mass_initial
    state = model.step(0.0, state, (0.0,) * 4, True, 1e-3)
    out = model.outputs(1e-3, state)
    assert out.F[0] > 0 and out.F[2] > 0
    assert out.load == pytest.approx(((out.tip1[0] + out.tip2[0]) / 2, (out.tip1[1] + out.tip2[1]) / 2))
    held_at = out.load
    state = model.step(1e-3, state, (0.0,) * 4, False, 1e-3)     # released: the load stays where it was left
    assert model.outputs(2e-3, state).load == held_at and model.outputs(2e-3, state).F == (0.0,) * 4


def test_a_step_depends_on_its_arguments_only():
    """No clock and no hidden state: the same (t, state, inputs, h) give the same next state,
    whatever the model did in between, and the state passed in is not changed."""
    model = DualArmModel(PlantParameters())
    state = PlantState(x=(0.6, 2.0, 1.85, -1.7, 0.1, -0.2, 0.3, 0.1))
    first = model.step(2.5, state, (20.0, 5.0, -10.0, 3.0), True, 1e-3)
    model.step(4.0, first, (-50.0, 0.0, 50.0, 0.0), True, 2e-3)
    assert model.step(2.5, state, (20.0, 5.0, -10.0, 3.0), True, 1e-3) == first
    assert state == PlantState(x=(0.6, 2.0, 1.85, -1.7, 0.1, -0.2, 0.3, 0.1))


@pytest.mark.parametrize("field,value", [("m", (1.5, 0.0, 1.5, 1.5)), ("L", (1.2, 1.2, -1.0, 1.2)),
                                         ("mu", 0.0), ("noise_period", -1e-3), ("max_substep", 0.0),
                                         ("load_mass_final", -2.0), ("d1", float("nan")), ("noise_seed", -1)])
def test_invalid_plant_parameters_name_the_parameter(field, value):
    with pytest.raises(ValueError, match=field.split("_")[0]):
        PlantParameters(**{field: value})
