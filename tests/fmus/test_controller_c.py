"""The controller's C model (controller/native.c, the model contract of fmus/c/standalone/model.h)
against the MimoFsmcController adapter's Python path: the same values bit for bit where Python
succeeds, and where it raises the same (status, "Type: message") from controller_explain."""
from __future__ import annotations

import ctypes
import math

import pytest

from controller import native
from controller.native import NativeLibrary
from controller.sampled import ControllerState
from controller.sliding_mode import ControllerParameters, SlidingModeLaw
from fmus.controller_fmu import MimoFsmcController
from plant.layout import parameter_values
from twins import compiled_twin, python_slave

ERROR = 3
FSMC, SMC = ControllerParameters(), ControllerParameters(fuzzy=False)
#: theta_ref, omega_ref, theta, omega: small errors near the initial pose.
NEAR = [0.1, 2.0, 3.0, -2.1, 0.5, -0.2, 0.1, 0.3, 0.09, 2.01, 3.005, -2.1, 0.4, -0.1, 0.1, 0.35]


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> NativeLibrary:
    return compiled_twin(native, tmp_path_factory)


@pytest.fixture
def python_adapter(monkeypatch):
    """``make(params)``: a MimoFsmcController on its Python path (no compiled law), set up."""
    monkeypatch.setattr(native, "find", lambda: None)
    return lambda params: python_slave(MimoFsmcController, native, params)


def _python(slave, state, t, h, inputs):
    """The adapter's outputs at t (all its values, de too), then its advance over h (h None: none)."""
    slave.state = state
    slave._time = t
    slave.values.reals[slave._inputs] = list(inputs)
    try:
        flat, vdot = slave._law()
        if h is None:
            return "ok", (*flat, *vdot)
        slave.advance(t, h)
        return "ok", (*flat, *vdot), slave.state.pack()
    except Exception as exc:
        return "failed", ERROR, f"{type(exc).__name__}: {exc}"


def _c(model, state, t, h, inputs):
    model.state[:] = state.pack()
    code, values = model.evaluate(t, inputs)
    if not code and h is not None:
        code = model.advance(t, h, values)
        if not code:
            return "ok", values, tuple(model.state)
    if code:
        assert tuple(model.state) == state.pack()
        return ("failed", *model.explain(code, t, 0.0 if h is None else h, inputs))
    return "ok", values


def _compare(library, python_adapter, params, inputs, t=0.25, h=None, state=ControllerState()):
    python = _python(python_adapter(params), state, t, h, inputs)
    assert _c(library.controller(params), state, t, h, inputs) == python
    return python


@pytest.mark.parametrize("params, position, value, message", [
    (FSMC, 0, math.nan, "ValueError: e[0] must be finite, got nan"),
    (FSMC, 9, math.inf, "ValueError: e[1] must be finite, got -inf"),
    (FSMC, 6, -math.inf, "ValueError: de[2] must be finite, got -inf"),
    (FSMC, 15, math.nan, "ValueError: de[3] must be finite, got nan"),
    (SMC, 9, math.inf, "ValueError: math domain error"),
    (SMC, 0, 1e200, "OverflowError: (34, 'Numerical result out of range')"),
    (FSMC, 4, 1e160, "OverflowError: (34, 'Numerical result out of range')"),
    (SMC, 12, math.nan, "ValueError: non-finite control torque u=(nan, nan, "),
])
def test_each_failure_of_the_law_is_pythons(library, python_adapter, params, position, value, message):
    inputs = list(NEAR)
    inputs[position] = value
    result = _compare(library, python_adapter, params, inputs)
    assert result[:2] == ("failed", ERROR) and result[2].startswith(message), result


def test_a_torque_that_is_not_finite_names_every_input(library, python_adapter):
    """An infinite filter state (a filter step that overflowed), finite inputs."""
    state = ControllerState((math.inf, 0.0, 0.0, 0.0))
    result = _compare(library, python_adapter, FSMC, NEAR, state=state)
    assert result[2].startswith("ValueError: non-finite control torque u=(inf, ") and \
        result[2].endswith(f"omega={tuple(NEAR[12:])!r}, u_eq_hat=(inf, 0.0, 0.0, 0.0)")


def test_finite_torques_whose_sum_overflows_are_no_error(library, python_adapter):
    """The check is on each torque (Python's sum() of floats is compensated from 3.12 on: the C
    could not follow its decision)."""
    state = ControllerState((1e308, 1e308, -1e308, -1e308))
    result = _compare(library, python_adapter, SMC, [0.0] * 16, state=state)
    assert result[0] == "ok" and result[1][:4] == (1e308, 1e308, -1e308, -1e308)


@pytest.mark.parametrize("params", [FSMC, SMC, ControllerParameters(
    SF_e=37.3, SF_de=2.9, lambda_centers=(0.1, 0.7, 1.3, 5.0, 20.0), Gamma_centers=(30.0, 80.0, 120.0, 500.0, 501.0),
    m_nom=(2.1, 0.7, 1.9, 1.1), I_nom=(0.05, 0.3, 0.11, 0.02), L_nom=(1.0, 0.8, 1.4, 1.1), k_nom=(0.5, 0.8, 0.3, 0.9))])
def test_evaluations_and_steps_are_pythons_bit_for_bit(library, python_adapter, params):
    state, t = ControllerState(), 0.0
    for k, h in enumerate([1e-3, 2.5e-3, 1e-3, 5e-4]):
        inputs = [v + 0.01 * k * (-1) ** i for i, v in enumerate(NEAR)]
        result = _compare(library, python_adapter, params, inputs, t=t, h=h, state=state)
        assert result[0] == "ok"
        state, t = ControllerState.unpack(result[2]), t + h
    assert state.previous_V is not None and result[1][-2:] != (0.0, 0.0)   # Vdot moved


def test_a_step_size_that_is_not_positive(library, python_adapter):
    result = _compare(library, python_adapter, FSMC, NEAR, t=0.5, h=-1e-3)
    assert result == ("failed", ERROR, "ValueError: step size must be positive and finite, got -0.001 at t=0.5")


@pytest.mark.parametrize("params", [FSMC, SMC, ControllerParameters(
    lambda_centers=(-3.0, -1.0, 0.25, 2.0, 9.5), Gamma_centers=(10.0, 11.0, 50.0, 51.0, 1000.0),
    m_nom=(2.1, 0.7, 1.9, 1.1), k_nom=(0.5, 0.8, 0.3, 0.9))])
def test_controller_setup_builds_pythons_constants(library, params):
    assert list(library.controller(params).consts) == native.constants(params)


def test_a_tunable_change_rebuilds_the_law_and_keeps_the_state(library):
    model = library.controller(FSMC)
    model.state[:] = (1.0, 2.0, 3.0, 4.0, 0.5, 0.25, 0.1, 1.0)
    tuned = ControllerParameters(Gamma_centers=(50.0, 75.0, 100.0, 150.0, 200.0), T_filter=0.02)
    model.setup(tuned, keep_state=True)
    assert list(model.consts) == native.constants(tuned) and tuple(model.state) == (1.0, 2.0, 3.0, 4.0, 0.5, 0.25,
                                                                                      0.1, 1.0)
    model.setup(tuned, keep_state=False)
    assert tuple(model.state) == ControllerState().pack()


@pytest.mark.parametrize("params", [
    ControllerParameters(k_nom=(1e200, 0.48, 0.48, 0.48), L_nom=(1e200, 1.2, 1.2, 1.2)),
    ControllerParameters(lambda_centers=(0.5, 1.0, 2.0, 4.0, 1e160)),
])
def test_a_setup_python_refuses_is_refused_with_its_message(library, params):
    with pytest.raises(OverflowError) as caught:
        SlidingModeLaw(params)
    memory = (ctypes.c_double * (library.size // 8 + 1))()
    values = (ctypes.c_double * native.PARAMETERS.size)(*parameter_values(params))
    code = library.setup(ctypes.addressof(memory), values, 0)
    status, text = ctypes.c_int(), ctypes.create_string_buffer(200)
    library.explain(ctypes.addressof(memory), code, 0.0, 0.0, None, ctypes.byref(status), text, 200)
    assert code and (status.value, text.value.decode()) == (ERROR, f"OverflowError: {caught.value}")


def test_centres_too_wide_for_smc_are_no_error(library):
    """SMC builds no fuzzy unit: its centres are never squared, in Python or in C."""
    params = ControllerParameters(fuzzy=False, lambda_centers=(0.5, 1.0, 2.0, 4.0, 1e160))
    assert list(library.controller(params).consts) == native.constants(params)
