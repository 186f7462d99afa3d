"""The sliding-mode law and the u_eq filter (docs/model.md)."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controller.fuzzy import FuzzyParameters
from controller.sampled import ControllerState, SampledController
from controller.sliding_mode import ControllerParameters, SlidingModeLaw, filter_rate, filter_step
from plant.dynamics import inertia
from plant.parameters import PlantParameters


def test_filter_discretization_equals_the_continuous_filter_under_a_held_input():
    T, h = 0.0011, 1e-3
    q0, u = (0.3, -2.0, 5.0, 0.0), (10.0, 4.0, -7.0, 1e-3)
    sol = solve_ivp(lambda t, q: filter_rate(q, u, T), (0.0, h), q0, method="DOP853", rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(filter_step(q0, u, h, T), sol.y[:, -1], rtol=1e-11, atol=1e-13)
    # and over several steps with the input changing between them
    q = q_exact = np.array(q0)
    for k in range(5):
        uk = tuple(np.array(u) * math.cos(k))
        q = np.array(filter_step(q, uk, h, T))
        q_exact = solve_ivp(lambda t, y: filter_rate(y, uk, T), (0, h), q_exact, method="DOP853",
                            rtol=1e-13, atol=1e-14).y[:, -1]
    np.testing.assert_allclose(q, q_exact, rtol=1e-10, atol=1e-12)


def test_smc_law_is_u_eq_plus_nominal_mass_matrix_times_gamma_sigma():
    params = ControllerParameters(fuzzy=False, lambda_smc=2.0, Gamma_smc=150.0)
    law = SlidingModeLaw(params)
    ref_th, ref_w = (0.1, 2.0, 3.0, -2.1), (0.5, -0.2, 0.1, 0.3)
    th, w = (0.09, 2.01, 3.005, -2.1), (0.4, -0.1, 0.1, 0.35)
    q = (1.0, -2.0, 0.5, 0.25)
    out = law.evaluate(ref_th, ref_w, th, w, q)
    e, de = np.subtract(ref_th, th), np.subtract(ref_w, w)
    sigma = 2.0 * e + de
    M = np.array(inertia(PlantParameters(), th))
    np.testing.assert_allclose(out.sigma, sigma, rtol=1e-15)
    np.testing.assert_allclose(out.u, np.array(q) + M @ (150.0 * sigma), rtol=1e-13)
    assert out.V == pytest.approx((0.5 * (sigma[0] ** 2 + sigma[1] ** 2), 0.5 * (sigma[2] ** 2 + sigma[3] ** 2)))
    assert out.u_eq == q


def test_nominal_parameters_change_the_model_based_term():
    base = SlidingModeLaw(ControllerParameters(fuzzy=False))
    heavy = SlidingModeLaw(ControllerParameters(fuzzy=False, m_nom=(3.0, 1.5, 1.5, 1.5)))
    args = ((0.1,) * 4, (0.0,) * 4, (0.0,) * 4, (0.0,) * 4, (0.0,) * 4)
    assert heavy.evaluate(*args).u[0] > base.evaluate(*args).u[0]
    assert heavy.evaluate(*args).u[2] == base.evaluate(*args).u[2]


def test_fuzzy_gains_come_from_the_fuzzy_unit():
    law = SlidingModeLaw(ControllerParameters(fuzzy=True))
    out = law.evaluate((0.0,) * 4, (0.0,) * 4, (0.0,) * 4, (0.0,) * 4, (0.0,) * 4)
    # e = de = 0 fires Z/Z -> M(M): the centroid of the M triangles (1, 2, 4) and (150, 200, 300)
    assert out.lambda_ == pytest.approx((7 / 3,) * 4)
    assert out.Gamma == pytest.approx((650 / 3,) * 4)


def test_sampled_controller_filter_and_vdot():
    params = ControllerParameters(fuzzy=False)
    ctl = SampledController(params)
    ref = ((0.01, 0.0, 0.0, 0.0), (0.0,) * 4)
    state0 = ControllerState()
    out0, vdot0 = ctl.output(0.0, state0, *ref, (0.0,) * 4, (0.0,) * 4)
    assert vdot0 == (0.0, 0.0) and out0.u_eq == (0.0,) * 4
    state1 = ctl.advance(0.0, state0, out0, 1e-3)
    assert state1.u_eq_hat == pytest.approx(filter_step((0.0,) * 4, out0.u, 1e-3, params.T_filter))
    assert state0 == ControllerState()   # a state is a value: advancing makes a new one
    out1, vdot1 = ctl.output(1e-3, state1, (0.02, 0.0, 0.0, 0.0), (0.0,) * 4, (0.0,) * 4, (0.0,) * 4)
    assert vdot1[0] == pytest.approx((out1.V[0] - out0.V[0]) / 1e-3)
    assert ctl.output(1e-3, state1, (0.02, 0.0, 0.0, 0.0), (0.0,) * 4, (0.0,) * 4, (0.0,) * 4) == (out1, vdot1)
    with pytest.raises(ValueError, match="step size"):
        ctl.advance(1e-3, state1, out1, 0.0)


def test_the_controller_defaults_are_the_fuzzy_units_and_the_plants():
    params, fuzzy, plant = ControllerParameters(), FuzzyParameters(), PlantParameters()
    assert params.fuzzy_parameters() == fuzzy
    assert (params.m_nom, params.I_nom, params.L_nom, params.k_nom) == (plant.m, plant.I, plant.L, plant.k)


@pytest.mark.parametrize("field,value", [("T_filter", 0.0), ("lambda_smc", -1.0), ("Gamma_smc", float("inf")),
                                         ("m_nom", (1.0, 1.0, 0.0, 1.0)), ("SF_e", -5.0),
                                         ("lambda_centers", (1, 2, 3, 3, 5))])
def test_invalid_controller_parameters_name_the_parameter(field, value):
    with pytest.raises(ValueError, match=field.split("_")[0]):
        ControllerParameters(**{field: value})


@pytest.mark.parametrize("fuzzy", [True, False])
def test_non_finite_inputs_raise_instead_of_giving_nan(fuzzy):
    law = SlidingModeLaw(ControllerParameters(fuzzy=fuzzy))
    with pytest.raises(ValueError, match="theta|e"):
        law.evaluate((0.0,) * 4, (0.0,) * 4, (float("nan"), 0.0, 0.0, 0.0), (0.0,) * 4, (0.0,) * 4)
