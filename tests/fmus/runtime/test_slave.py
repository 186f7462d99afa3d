"""The adapter base (fmus.runtime.slave) through real FMI calls: fmpy on FMUs built by fmus.packaging.

The demo FMUs (demo_slave.py, demo_slave_b.py) are tiny, so these tests check the base:
feedthrough, Initialization Mode, tunable parameters, time bookkeeping, the FMU state, the
error statuses and their log messages, and the isolation of several FMUs in one process.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
from fmpy import extract, simulate_fmu

from fmi_harness import DISCARD, ERROR, OK, Instance, demo_fmu, exact_lag, status_of

# ----------------------------------------------------------------------------- behaviour


def test_simulate_fmu_runs_the_demo_and_matches_the_exact_solution():
    result = simulate_fmu(str(demo_fmu()), stop_time=0.5, step_size=1e-3, start_values={"u": 1.0})
    assert len(result) == 501
    for row in result[::50]:
        assert row["x"] == pytest.approx(exact_lag(row["time"], 1.0), rel=1e-12, abs=1e-14)
    assert result["y[1]"][-1] == 1.0 and result["y[2]"][-1] == -2.0
    assert result["steps"][-1] == 500 and result["library_version"][-1] == 1


def test_feedthrough_outputs_follow_an_input_at_the_same_communication_point():
    fmu = Instance(demo_fmu()).start()
    fmu.step(1e-3)
    x = fmu.get("x")
    fmu.set("u", 3.0)
    assert (fmu.get("y[1]"), fmu.get("y[2]")) == (3.0, -6.0)
    assert fmu.get("x") == x  # a state: unchanged until the next doStep
    fmu.set("enable", False)
    assert fmu.get("enabled") is False
    fmu.close()


def test_outputs_are_computed_in_initialization_mode_and_follow_parameters():
    fmu = Instance(demo_fmu())
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set("x_start", 2.0)
    assert fmu.get("x") == 2.0
    fmu.set("x_start", 3.0)  # setup_model runs again
    assert fmu.get("x") == 3.0
    fmu.fmu.exitInitializationMode()
    assert fmu.get("x") == 3.0 and fmu.log_text(at_least=1) == ""
    fmu.close()


def test_a_tunable_parameter_is_applied_between_steps():
    fmu = Instance(demo_fmu()).start({"u": 2.0})
    fmu.step(1e-3)
    fmu.set("gain[1]", 5.0)
    assert fmu.get("y[1]") == 10.0
    fmu.step(1e-3)
    assert fmu.get("y[1]") == 10.0
    fmu.close()


def test_get_step_set_step_reproduces_the_outputs_bit_for_bit():
    fmu = Instance(demo_fmu()).start({"noise_std": 0.3, "seed": 7})
    for n in range(20):
        fmu.set("u", math.sin(n))
        fmu.step(1e-3)
    saved_time = fmu.time
    state = fmu.fmu.getFMUstate()

    def run():
        fmu.time = saved_time
        rows = []
        for n in range(30):
            fmu.set("u", math.cos(n))
            fmu.step(1e-3 if n % 3 else 2.5e-3)
            rows.append(fmu.outputs())
        return rows

    first = run()
    fmu.fmu.setFMUstate(state)
    second = run()
    fmu.fmu.setFMUstate(state)  # the same state restores twice
    third = run()
    fmu.fmu.freeFMUstate(state)
    assert first == second == third
    assert len({row[0] for row in first}) == 30  # x moved, with noise
    fmu.close()


def test_a_state_saved_before_initialization_restores_the_start():
    fmu = Instance(demo_fmu())
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set("noise_std", 0.2)
    state = fmu.fmu.getFMUstate()  # the model is not set up yet
    fmu.fmu.exitInitializationMode()

    def run():
        fmu.time = 0.0
        rows = []
        for _ in range(10):
            fmu.step(1e-3)
            rows.append(fmu.outputs())
        return rows

    first = run()
    fmu.fmu.setFMUstate(state)
    assert run() == first
    fmu.fmu.freeFMUstate(state)
    fmu.close()


def test_a_state_restores_after_reset_into_the_new_instance():
    fmu = Instance(demo_fmu()).start({"noise_std": 0.2, "u": 1.0})
    for _ in range(5):
        fmu.step(1e-3)
    saved_time, state = fmu.time, fmu.fmu.getFMUstate()
    expected = []
    for _ in range(5):
        fmu.step(1e-3)
        expected.append(fmu.outputs())
    fmu.fmu.reset()  # pythonfmu makes a new Python instance
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.fmu.setFMUstate(state)
    fmu.fmu.exitInitializationMode()
    fmu.time = saved_time
    again = []
    for _ in range(5):
        fmu.step(1e-3)
        again.append(fmu.outputs())
    assert again == expected and fmu.log_text() == ""
    fmu.fmu.freeFMUstate(state)
    fmu.close()


def test_variable_communication_step_sizes_are_handled():
    fmu = Instance(demo_fmu()).start({"u": 1.0})
    for h in [1e-3, 2.5e-3, 1e-4, 0.0371, 1e-6, 0.2, 3e-3]:
        fmu.step(h)
        assert fmu.get("x") == pytest.approx(exact_lag(fmu.time, 1.0), rel=1e-12)
    assert fmu.get("steps") == 7
    fmu.close()


def test_the_fmu_time_is_start_plus_n_times_step_bit_for_bit():
    fmu = Instance(demo_fmu("counter")).start(start_time=0.25)
    h = 1e-3
    for n in range(1, 1001):
        # the master accumulates its time; the FMU keeps t = t0 + n * h exactly
        fmu.step(h)
        assert fmu.get("t") == 0.25 + n * h
    assert fmu.time != 0.25 + 1000 * h  # the accumulated time has drifted, within tolerance
    fmu.step(0.5)
    assert fmu.get("t") == (0.25 + 1000 * h) + 0.5
    fmu.close()


def test_two_instances_of_one_fmu_do_not_interfere():
    def run_alone(k, u):
        fmu = Instance(demo_fmu(), name=f"alone{k}").start({"k": k, "noise_std": 0.1, "seed": int(k)})
        fmu.set("u", u)
        rows = []
        for _ in range(40):
            fmu.step(1e-3)
            rows.append(fmu.outputs())
        fmu.close()
        return rows

    expected_a, expected_b = run_alone(1.0, 2.0), run_alone(5.0, -1.0)
    a = Instance(demo_fmu(), name="a").start({"k": 1.0, "noise_std": 0.1, "seed": 1})
    b = Instance(demo_fmu(), name="b").start({"k": 5.0, "noise_std": 0.1, "seed": 5})
    a.set("u", 2.0)
    b.set("u", -1.0)
    rows_a, rows_b = [], []
    for _ in range(40):
        a.step(1e-3)
        b.step(1e-3)
        rows_a.append(a.outputs())
        rows_b.append(b.outputs())
    assert rows_a == expected_a and rows_b == expected_b
    a.close()
    b.close()


def test_two_fmus_with_clashing_package_names_run_their_own_copies(tmp_path):
    import fmus.runtime.slave as host_slave

    lag = Instance(demo_fmu("lag")).start()
    counter = Instance(demo_fmu("counter")).start({"increment": 3})
    # a second extraction of the same FMU: same module names, another folder
    again = Path(extract(str(demo_fmu("counter")), unzipdir=str(tmp_path)))
    counter_2 = Instance(demo_fmu("counter"), unzip_dir=again)
    counter_2.start({"increment": 1})
    for _ in range(4):
        lag.step(1e-3)
        counter.step(1e-3)
        counter_2.step(1e-3)
    assert lag.get("library_version") == 1 and counter.get("library_version") == 2
    assert (counter.get("count"), counter_2.get("count")) == (12, 4)
    assert counter.get("embedded") is True  # fmus.runtime from the FMU, not the project's
    assert "demolib" not in sys.modules  # nothing leaked into the host
    assert sys.modules["fmus.runtime.slave"] is host_slave
    for fmu in (lag, counter, counter_2):
        fmu.close()


# ----------------------------------------------------------------------------- bad input


def _started(parameters=None):
    return Instance(demo_fmu()).start(parameters)


def test_a_nan_input_returns_error_and_names_variable_value_and_time():
    fmu = _started()
    fmu.step(1e-3)
    assert status_of(fmu.set, "u", math.nan) == ERROR
    assert "input u = nan rejected: not a finite number" in fmu.log_text()
    assert "t=0.001" in fmu.log_text()
    assert fmu.get("y[1]") == 0.0  # the value was not taken
    # the instance is in the error state: no more steps
    assert status_of(fmu.step, 1e-3) == ERROR
    assert "in the error state" in fmu.log_text()
    fmu.close()


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_a_non_finite_parameter_returns_error(value):
    fmu = Instance(demo_fmu())
    fmu.fmu.setupExperiment(startTime=0.0)
    assert status_of(fmu.set, "k", value) == ERROR
    assert f"parameter k = {value!r} rejected: not a finite number" in fmu.log_text()
    assert "t=0.0" in fmu.log_text()
    fmu.fmu.enterInitializationMode()
    assert status_of(fmu.fmu.exitInitializationMode) == ERROR
    fmu.close()


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_a_non_positive_or_non_finite_step_size_returns_error(h):
    fmu = _started()
    assert status_of(fmu.fmu.doStep, 0.0, h) == ERROR
    assert f"communicationStepSize = {h!r} must be positive and finite" in fmu.log_text()
    assert "t=0.0" in fmu.log_text()
    fmu.close()


def test_a_step_too_small_to_advance_the_time_returns_error():
    fmu = Instance(demo_fmu()).start(start_time=1e6)
    assert status_of(fmu.fmu.doStep, 1e6, 1e-12) == ERROR
    assert "too small to advance the time" in fmu.log_text()
    fmu.close()


@pytest.mark.parametrize("current", [0.5, 0.001 + 1e-6, -0.001, math.nan])
def test_a_communication_point_other_than_the_fmu_time_returns_error(current):
    fmu = _started()
    fmu.step(1e-3)
    assert status_of(fmu.fmu.doStep, current, 1e-3) == ERROR
    assert f"currentCommunicationPoint = {current!r} is not the FMU's time t=0.001" in fmu.log_text()
    fmu.close()


def test_a_fixed_parameter_set_after_initialization_returns_error():
    fmu = _started()
    fmu.step(1e-3)
    assert status_of(fmu.set, "k", 3.0) == ERROR
    assert "fixed parameter k cannot be changed after initialization (value 3.0 rejected)" in fmu.log_text()
    assert "t=0.001" in fmu.log_text()
    assert status_of(fmu.set, "seed", 3) == ERROR  # Integer parameters too
    fmu.close()


def test_a_state_that_becomes_non_finite_returns_error():
    fmu = _started({"x_start": -1.5e308, "u_max": 1.7e308, "u": 1.5e308, "gain[1]": 0.0, "gain[2]": 0.0})
    assert status_of(fmu.step, 1e-3) == ERROR
    assert "output x = -inf at t=0.001 is not a finite number" in fmu.log_text()
    fmu.close()


def test_a_feedthrough_output_that_becomes_non_finite_returns_error():
    fmu = _started({"gain[1]": 10.0})
    fmu.set("u", 1e308)
    values = []
    assert status_of(lambda: values.extend(fmu.fmu.getReal([fmu.vr("y[1]")]))) == ERROR
    assert "output y[1] = inf at t=0.0 is not a finite number" in fmu.log_text()
    fmu.close()


def test_an_exception_in_a_hook_returns_error_with_the_time():
    """A ValueError names the bad value itself: its message is logged, without a traceback."""
    fmu = Instance(demo_fmu())
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set("k", -1.0)
    assert status_of(fmu.fmu.exitInitializationMode) == ERROR
    text = fmu.log_text()
    assert "failed at t=0.0: ValueError: k must be positive, not -1.0" in text
    assert "Traceback" not in text
    fmu.close()


def test_a_library_failure_mapped_to_discard_returns_discard_and_a_saved_state_recovers():
    fmu = _started()
    fmu.step(1e-3)
    state = fmu.fmu.getFMUstate()
    fmu.set("u", 2e6)  # beyond u_max: the library raises StepFailed
    assert status_of(fmu.fmu.doStep, 1e-3, 1e-3) == DISCARD
    assert "StepFailed: |u| = 2000000.0 exceeds u_max = 1000000.0" in fmu.log_text(DISCARD)
    assert status_of(fmu.fmu.doStep, 1e-3, 1e-3) == ERROR  # no stepping on after a discard
    fmu.fmu.setFMUstate(state)
    fmu.fmu.freeFMUstate(state)
    fmu.set("u", 1.0)
    assert status_of(fmu.fmu.doStep, 1e-3, 1e-3) == OK
    fmu.close()


@pytest.mark.parametrize("name, value, expected", [
    ("seed", 5000, "parameter seed = 5000 rejected: outside [0, 1000]"),
    ("noise_std", -1.0, "parameter noise_std = -1.0 rejected: outside [0.0, None]"),
    ("x", 1.0, "output x cannot be set (value 1.0 rejected)"),
])
def test_out_of_range_values_and_outputs_are_rejected(name, value, expected):
    fmu = Instance(demo_fmu())
    fmu.fmu.setupExperiment(startTime=0.0)
    assert status_of(fmu.set, name, value) == ERROR
    assert expected in fmu.log_text()
    fmu.close()


def test_wrong_value_references_return_error():
    fmu = _started()
    steps = fmu.vr("steps")
    assert status_of(fmu.fmu.getReal, [steps]) == ERROR
    assert f"value reference {steps} (steps) is Integer, not Real" in fmu.log_text()
    assert status_of(fmu.fmu.getInteger, [999]) == ERROR
    assert "value reference 999 does not exist" in fmu.log_text()
    assert status_of(fmu.fmu.setReal, [fmu.vr("enable")], [1.0]) == ERROR
    fmu.close()


def test_reset_leaves_the_error_state():
    fmu = _started()
    assert status_of(fmu.set, "u", math.inf) == ERROR
    fmu.fmu.reset()
    fmu.start({"u": 1.0})
    fmu.step(1e-3)
    assert fmu.get("x") == pytest.approx(exact_lag(1e-3, 1.0))
    fmu.close()


def test_a_percent_sign_in_a_message_reaches_the_logger_intact():
    # the master's logger reads the message as a printf format: the base escapes '%'
    fmu = Instance(demo_fmu())
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set("u_max", -1.0)
    assert status_of(fmu.fmu.exitInitializationMode) == ERROR
    assert "ValueError: u_max must be positive (100% of the steps would fail), not -1.0" in fmu.log_text()
    fmu.close()


def test_without_the_shim_a_bad_input_surfaces_at_the_next_step_as_discard():
    """pythonfmu's own binary cannot return fmi2Error from a setter (see fmus.runtime.slave)."""
    fmu = Instance(demo_fmu(status_shim=False)).start()
    assert status_of(fmu.set, "u", math.nan) == OK  # the limitation the shim removes
    assert "input u = nan rejected" in fmu.log_text()
    assert status_of(fmu.step, 1e-3) == DISCARD
    assert "refused at t=0.0: the instance is in the error state" in fmu.log_text()
    fmu.close()
