"""Runs and stop times; an FMU that ends the simulation itself.

TinyLinear (C) refuses a step past the stop time given in fmi2SetupExperiment, as FMUs may,
and asks to end the simulation (fmi2Discard, then fmi2Terminated) at its parameter stop_at.
"""

import logging

import fmpy

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from orchestration.master import Execution, OrchestrationError, System, TimeSeriesRecorder, read_csv, simulate

H = 0.1


def linear(fmu, **starts) -> System:
    system = System("linear")
    system.add_instance("lin", fmu)
    for name, value in {"a": -1.0, "b": 1.0, "x0": 1.0, **starts}.items():
        system.set_start(f"lin.{name}", value)
    return system


def test_two_runs_in_a_row_give_the_one_run(c_fmus):
    recorder = TimeSeriesRecorder(["lin.x"])
    with Execution(linear(c_fmus["deps"]), step=H, observers=[recorder]) as execution:
        execution.run(0.5)
        execution.run(1.0)
    once = simulate(linear(c_fmus["deps"]), 1.0, step=H, variables=["lin.x"], progress=False)
    np.testing.assert_array_equal(recorder.result(), once)


def test_a_run_beyond_the_executions_stop_is_refused_before_any_step(c_fmus):
    recorder = TimeSeriesRecorder(["lin.x"])
    with Execution(linear(c_fmus["deps"]), step=H, observers=[recorder], stop=0.5) as execution:
        execution.run(0.5)
        with pytest.raises(OrchestrationError, match=r"run\(stop=1\.0\) is beyond the Execution's stop time 0\.5"):
            execution.run(1.0)
        assert execution.time == pytest.approx(0.5)
    assert len(recorder.result()) == 6


def test_the_stop_time_reaches_the_fmus(c_fmus):
    """With stop=0.5 given, the FMU itself refuses a step past it (bypassing the master's check)."""
    with Execution(linear(c_fmus["deps"]), step=H, stop=0.5) as execution:
        execution.run(0.5)
        with pytest.raises(FMICallException):
            execution._do_steps[0](0.5, H, 1)
        assert any("a step to 0.6 passes the stop time 0.5" in m for m in execution.messages("lin"))


def test_an_fmu_that_ends_the_simulation_ends_the_run_cleanly(c_fmus, tmp_path, caplog):
    path = tmp_path / "ended.csv"
    recorder = TimeSeriesRecorder(["lin.x"], path=path)
    with caplog.at_level(logging.INFO, logger="orchestration.master"):
        with Execution(linear(c_fmus["deps"], stop_at=0.25), step=H, observers=[recorder]) as execution:
            execution.run(1.0)   # returns: no error
            assert execution.ended_by == "lin" and execution.time == pytest.approx(0.2)
            with pytest.raises(OrchestrationError, match="ended at t=0.2.* by instance 'lin'"):
                execution.run(1.0)
    rows = read_csv(path)   # complete, not partial
    np.testing.assert_allclose(rows["time"], [0.0, 0.1, 0.2])
    np.testing.assert_allclose(rows["lin.x"], np.exp(-rows["time"]), rtol=1e-12)
    assert any("instance 'lin' ended the simulation" in r.getMessage() for r in caplog.records)


def test_a_pythonfmu_slave_whose_step_returns_false_asks_to_end_as_fmpy_reads_it(tiny_source):
    """pythonfmu 0.7 reports fmi2Terminated after a discarded step: TinySource (fail_mode 1
    returns False from do_step at fail_time) ends the run, as in fmpy.simulate_fmu. (The
    project's FMUs answer false: their discarded steps are failures, tests/orchestration/dualarm.)"""
    system = System()
    system.add_instance("src", tiny_source)
    system.set_start("src.fail_time", 0.25)
    system.set_start("src.fail_mode", 1)
    recorder = TimeSeriesRecorder(["src.y"])
    with Execution(system, step=H, observers=[recorder]) as execution:
        execution.run(1.0)
        assert execution.ended_by == "src"
    np.testing.assert_allclose(recorder.result()["time"], [0.0, 0.1, 0.2])
    fmpy_result = fmpy.simulate_fmu(str(tiny_source), stop_time=1.0, output_interval=H,
                                    start_values={"fail_time": 0.25, "fail_mode": 1})
    assert fmpy_result["time"][-1] <= 0.3


@pytest.fixture(scope="module")
def tiny_source(tmp_path_factory):
    from tiny_fmus import build_tiny_fmus

    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_runs"))["source"]
