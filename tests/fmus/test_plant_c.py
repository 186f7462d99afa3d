"""The plant's C model (plant/native.c, the model contract of fmus/c/standalone/model.h) against the
DualArmPlant adapter's Python path: the same values bit for bit where Python succeeds, and where it
raises the same (status, "Type: message") from plant_explain, driven through ctypes."""
from __future__ import annotations

import dataclasses
import math

import pytest

from controller.trajectory import Trajectory, TrajectoryParameters
from fmus.plant_fmu import DualArmPlant
from plant import native
from plant.layout import parameter_values
from plant.model import DualArmModel, PlantState
from plant.parameters import PlantParameters
from twins import compiled_twin, python_slave

DISCARD, ERROR = 2, 3
STUCK = (-0.0814, 2.5297, 3.2228, -2.5298, -0.087, -0.096, 0.086, 0.094)   # no force solution (test_dynamics)


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> native.NativeLibrary:
    return compiled_twin(native, tmp_path_factory)


@pytest.fixture
def python_adapter(monkeypatch):
    """``make(params)``: a DualArmPlant on its Python path (no compiled plant), set up."""
    monkeypatch.setattr(native, "find", lambda: None)
    return lambda params: python_slave(DualArmPlant, native, params)


def _python_advance(slave, state, t, h, end, u, grip):
    """What the adapter's doStep does: advance (with its wording), then the outputs at end."""
    slave.state = state
    slave.values.reals[slave._u] = list(u)
    slave.values.ints[slave._grip] = grip
    try:
        slave.advance(t, h)
        return "ok", slave.state.pack(), slave.model.output_vector(end, slave.state)
    except Exception as exc:
        return "failed", DISCARD if isinstance(exc, slave.discard_on) else ERROR, f"{type(exc).__name__}: {exc}"


def _c_advance(model, state, t, h, end, u, grip):
    model.state[:] = state.pack()
    code, out = model.advance(t, h, end, u, grip)
    if code:
        status, text = model.explain(code, t, h, [*u, 1.0 if grip else 0.0])
        assert tuple(model.state) == state.pack()   # a failed step changes nothing
        return "failed", status, text
    return "ok", tuple(model.state), out


def _compare(library, python_adapter, params, state, t, h, u, grip, end=None):
    end = t + h if end is None else end
    python = _python_advance(python_adapter(params), state, t, h, end, u, grip)
    c = _c_advance(library.plant(params), state, t, h, end, u, grip)
    assert c == python
    return python


NO_NOISE = PlantParameters(noise_std=0.0)
HOLDING = Trajectory(TrajectoryParameters()).evaluate(2.5)   # a pose of the transport, the load held


@pytest.mark.parametrize("name, params, state, t, h, u, grip, expected", [
    ("force solve", PlantParameters(load_mass_initial=2.0, noise_std=0.0), STUCK, 0.0, 1e-3, (1.0,) * 4, True,
     (DISCARD, "ForceSolveError: implicit interaction-force solve did not converge in 30 Newton iterations (load "
               "mass 2.0 kg, last load acceleration")),
    ("non-finite state", NO_NOISE, None, 0.0, 1e-3, (1e305, 0.0, 0.0, 0.0), False,
     (ERROR, "NonFiniteStateError: the state (theta[1..4], omega[1..4]) became non-finite over the step from "
             "t=0.0 to t=0.001 with u[1..4] = (1e+305, 0.0, 0.0, 0.0), grip = False: plant state became "
             "non-finite at t=0.001: x=(")),
    ("an infinite angle in a stage", NO_NOISE, (0.0, 2.6, 3.1, -2.6, 0.0, 1e150, 0.0, 0.0), 0.0, 1e-3, (0.0,) * 4,
     False, (ERROR, "ValueError: math domain error")),
    ("x ** 2 overflows in the force solve", NO_NOISE, None, 0.0, 1e-3, (1e300, -1e300, 1e300, 1e300), True,
     (ERROR, "OverflowError: (34, 'Numerical result out of range')")),
    ("a time whose noise index is infinite", PlantParameters(), None, 1e306, 1e-3, (0.0,) * 4, False,
     (ERROR, "OverflowError: cannot convert float infinity to integer")),
    ("a time before 0", PlantParameters(), None, -1.0, 1e-3, (0.0,) * 4, False,
     (ERROR, "ValueError: noise interval index must be non-negative, got -1000 (time before 0?)")),
    ("long before 0: the index's every digit", PlantParameters(), None, -1e300, 1e-3, (0.0,) * 4, False,
     (ERROR, f"ValueError: noise interval index must be non-negative, got {math.floor(-1e300 / 1e-3)} (time")),
    ("a step size that is not positive", PlantParameters(), None, 0.5, -1e-3, (0.0,) * 4, False,
     (ERROR, "ValueError: step size must be positive and finite, got -0.001 at t=0.5")),
    ("too many substeps", PlantParameters(), None, 0.0, 1000.0, (0.0,) * 4, False,
     (ERROR, "ValueError: a step of 1000.0 s would take 4000000.0 RK4 substeps (of at most max_substep = 0.00025 s, "
             "and at least one per noise interval of noise_period = 0.001 s while noise_std > 0), more than the "
             "1000000 a step may take: take shorter communication steps")),
])
def test_each_failure_is_pythons(library, python_adapter, name, params, state, t, h, u, grip, expected):
    state = DualArmModel(params).initial_state() if state is None else PlantState(tuple(state))
    result = _compare(library, python_adapter, params, state, t, h, u, grip)
    assert result[0] == "failed" and result[1] == expected[0] and result[2].startswith(expected[1]), result


def test_too_many_substeps_of_max_substep_alone(library, python_adapter):
    params = PlantParameters(noise_std=0.0, max_substep=1e-9)
    result = _compare(library, python_adapter, params, DualArmModel(params).initial_state(), 0.0, 1e-2,
                      (0.0,) * 4, False)
    assert result[2].startswith("ValueError: a step of 0.01 s would take 10000000.0 RK4 substeps")


@pytest.mark.parametrize("change_time, t, h", [
    (0.002, 0.0015, 1e-3),           # the load change exactly on a noise boundary: a piece of no length
    (0.002, 0.0010000000000000002, 1e-3),
    (3.0, 2.9995, 1e-3),
    (0.0, 0.0, 1e-3),
])
def test_a_load_change_on_a_noise_boundary_is_computed_as_python_does(library, python_adapter, change_time, t, h):
    params = PlantParameters(load_mass_change_time=change_time, load_mass_initial=0.5, load_mass_final=1.5)
    state = PlantState((*HOLDING.theta, *HOLDING.omega), held=True)
    result = _compare(library, python_adapter, params, state, t, h, (1.0, -2.0, 3.0, -1.0), True)
    assert result[0] == "ok"


@pytest.mark.parametrize("params", [PlantParameters(), PlantParameters(noise_period=1e-6, noise_seed=77),
                                    PlantParameters(b=(0.1, 0.2, 0.1, 0.2), mu=0.6, max_substep=1e-3)])
def test_steps_are_pythons_bit_for_bit(library, python_adapter, params):
    """Grip, release (the load stays where it was left), a step off the FMU's grid, noise boundaries."""
    state = DualArmModel(params).initial_state()
    t = 0.0
    for k, (h, grip) in enumerate([(1e-3, False), (1e-3, True), (2.5e-3, True), (5e-4, False), (1e-3, False)]):
        result = _compare(library, python_adapter, params, state, t, h, (2.0, -1.0, 0.5, 1.0), grip,
                          end=t + h + (1e-17 if k == 2 else 0.0))
        assert result[0] == "ok"
        state, t = PlantState.unpack(result[1]), t + h


@pytest.mark.parametrize("t, expected", [
    (-1.0, (ERROR, "ValueError: noise interval index must be non-negative, got -1000 (time before 0?)")),
    (1e306, (ERROR, "OverflowError: cannot convert float infinity to integer")),
])
def test_an_evaluation_fails_as_pythons_outputs_do(library, t, expected):
    params = PlantParameters()
    model = library.plant(params)
    with pytest.raises(Exception) as caught:
        DualArmModel(params).output_vector(t, DualArmModel(params).initial_state())
    code, _ = model.evaluate(t)
    assert code and model.explain(code, t, 0.0, [0.0] * 5) == expected == \
        (ERROR, f"{type(caught.value).__name__}: {caught.value}")
    assert NO_NOISE.noise_std == 0.0 and library.plant(NO_NOISE).evaluate(-1.0)[0] == 0   # no noise, no row


@pytest.mark.parametrize("params", [PlantParameters(), PlantParameters(
    m=(1.1, 2.3, 0.7, 1.9), I=(0.1, 0.3, 0.25, 0.05), L=(1.0, 1.3, 0.9, 1.1), k=(0.3, 0.65, 0.45, 1.1),
    b=(0.0, 3.5, 110.0, 0.01), mu=0.42, g=9.80665, d2=1.7)])
def test_plant_setup_builds_pythons_constants_and_initial_state(library, params):
    model = library.plant(params)
    assert list(model.consts) == native.constants(params)
    assert tuple(model.state) == DualArmModel(params).initial_state().pack()


def test_setup_keeping_the_state_rebuilds_the_constants_only(library):
    model = library.plant(PlantParameters())
    model.state[:] = tuple(float(i) for i in range(15))
    other = dataclasses.replace(PlantParameters(), m=(2.0, 2.0, 2.0, 2.0))
    values = (native.ctypes.c_double * native.PARAMETERS.size)(*parameter_values(other))
    assert library.setup(model.address, values, 1) == 0
    assert list(model.consts) == native.constants(other) and tuple(model.state) == tuple(map(float, range(15)))


def test_a_setup_python_refuses_is_refused_with_its_message(library):
    params = PlantParameters(k=(1e200, 0.48, 0.48, 0.48), L=(1e200, 1.2, 1.2, 1.2))
    with pytest.raises(OverflowError) as caught:
        DualArmModel(params)
    values = (native.ctypes.c_double * native.PARAMETERS.size)(*parameter_values(params))
    memory = (native.ctypes.c_double * (library.size // 8 + 1))()
    code = library.setup(native.ctypes.addressof(memory), values, 0)
    status, text = native.ctypes.c_int(), native.ctypes.create_string_buffer(200)
    library.explain(native.ctypes.addressof(memory), code, 0.0, 0.0, None, native.ctypes.byref(status), text, 200)
    assert code and (status.value, text.value.decode()) == (ERROR, f"OverflowError: {caught.value}")


def test_the_shims_advance_leaves_a_step_with_a_non_finite_output_to_python(library, python_adapter):
    """d1 = 1e300: grasp_error squares to an infinity while the load is held. The model's advance
    gives it (the layer's output check refuses it, as the slave's does); the shim's keeps the state
    and leaves the step to Python, which takes it and reports the output."""
    params = PlantParameters(d1=1e300, noise_std=0.0)
    state = PlantState(DualArmModel(params).initial_state().x, held=True)
    python = _compare(library, python_adapter, params, state, 0.0, 1e-3, (0.0,) * 4, True)
    assert python[0] == "ok" and python[2][-1] == math.inf
    model = library.plant(params)
    model.state[:] = state.pack()
    out = (native.ctypes.c_double * native.OUTPUTS.size)()
    inputs = (native.ctypes.c_double * 5)(0.0, 0.0, 0.0, 0.0, 1.0)
    shim = native.ctypes.CFUNCTYPE(native.ctypes.c_int, native.ctypes.c_void_p, native.ctypes.c_double,
                                   native.ctypes.c_double, native.ctypes.c_double, native.ctypes.c_void_p,
                                   native.ctypes.c_void_p)(library.shim_advance_address)
    assert shim(model.address, 0.0, 1e-3, 1e-3, inputs, out) != 0 and tuple(model.state) == state.pack()
    state_ok = DualArmModel(PlantParameters()).initial_state()
    model = library.plant(PlantParameters())
    assert shim(model.address, 0.0, 1e-3, 1e-3, inputs, out) == 0 and tuple(model.state) != state_ok.pack()
