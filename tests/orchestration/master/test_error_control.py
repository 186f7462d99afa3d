"""Error-controlled communication steps (step doubling with FMU state rollback).

On two C FMUs coupled through their states (tiny_fmus.c_fmu.coupled_pair: a fast and a slow
mode, x(t) = expm(M t) x0), the error stays within the tolerance per second of the run while
taking far fewer steps than the fixed step of the same accuracy. benchmarks/bench_stepping.py
prints the full table.
"""

import numpy as np
import pytest
from scipy.linalg import expm
from tiny_fmus import build_tiny_fmus
from tiny_fmus.c_fmu import coupled_pair

from orchestration.master import (Execution, OrchestrationError, ProgressLog, System, TimeSeriesRecorder,
                                  resample)

STOP = 2.0


def run(system, **options):
    recorder = TimeSeriesRecorder(["p.x", "q.x"])
    with Execution(system, observers=[recorder], **options) as execution:
        execution.run(STOP)
        return recorder.result(), execution


def error(result, M, x0):
    """The largest deviation from x(t) = expm(M t) x0 (M symmetric: by its eigenvectors)."""
    rates, vectors = np.linalg.eigh(M)
    exact = (np.exp(np.outer(result["time"], rates)) * (vectors.T @ x0)) @ vectors.T
    assert np.allclose(exact[-1], expm(M * result["time"][-1]) @ x0)
    return np.max(np.abs(np.c_[result["p.x"], result["q.x"]] - exact))


def test_the_error_stays_within_the_tolerance_with_fewer_steps_than_the_fixed_step_of_that_accuracy(c_fmus):
    tolerance = 1e-3
    system, M, x0 = coupled_pair(c_fmus["deps"])
    result, execution = run(system, step=1e-3, tolerance=tolerance)
    stepper = execution.stepper
    assert result["time"][-1] == STOP and execution.step_count == stepper.accepted == len(result) - 1
    adaptive = error(result, M, x0)
    assert adaptive <= tolerance * STOP
    # the fixed step that is as accurate needs more steps than the adaptive run takes in all
    for h in (1e-2, 3e-3, 2e-3, 1e-3):
        fixed, _ = run(coupled_pair(c_fmus["deps"])[0], step=h)
        if error(fixed, M, x0) <= adaptive:
            break
    assert error(fixed, M, x0) <= adaptive, "no fixed step tried is as accurate"
    assert stepper.system_steps < len(fixed) - 1
    # the step grew after the fast transient
    steps = np.diff(result["time"])
    assert steps[-2] > 10 * steps[0]


def test_a_failing_step_is_retried_smaller_and_the_run_ends_exactly_at_its_stop(c_fmus):
    system, M, x0 = coupled_pair(c_fmus["deps"])
    result, execution = run(system, step=0.5, tolerance=1e-4)   # far too large a first step
    assert execution.stepper.rejected >= 1
    assert result["time"][-1] == STOP
    assert error(result, M, x0) <= 1e-4 * STOP


def test_the_step_stays_within_its_bounds(c_fmus):
    system, _, _ = coupled_pair(c_fmus["deps"])
    result, _ = run(system, step=1e-3, tolerance=1e-2, min_step=1e-3, max_step=0.05)
    steps = np.diff(result["time"])
    assert steps[:-1].min() >= 1e-3 * (1 - 1e-9) and steps.max() <= 0.05 * (1 + 1e-9)


def test_a_tolerance_that_cannot_be_met_at_the_minimum_step_is_an_error(c_fmus):
    system, _, _ = coupled_pair(c_fmus["deps"])
    with pytest.raises(OrchestrationError, match="even at the minimum step 0.01"):
        run(system, step=0.1, tolerance=1e-9, min_step=0.01)


def test_the_accepted_points_resample_onto_a_fixed_grid(c_fmus):
    system, M, x0 = coupled_pair(c_fmus["deps"])
    result, _ = run(system, step=1e-3, tolerance=1e-4)
    grid = np.linspace(0, STOP, 41)
    on_grid = resample(result, grid)
    assert np.array_equal(on_grid["time"], grid)
    assert error(on_grid, M, x0) <= 1e-3   # interpolation adds a little between the points
    with pytest.raises(ValueError, match="leaves the recorded span"):
        resample(result, [0.0, STOP + 1])


def test_progress_observers_follow_time_with_a_variable_step(c_fmus, caplog):
    system, _, _ = coupled_pair(c_fmus["deps"])
    with caplog.at_level("INFO", logger="orchestration.master.progress"):
        recorder = TimeSeriesRecorder(["p.x"])
        with Execution(system, step=1e-3, tolerance=1e-4, observers=[recorder, ProgressLog(0.0)]) as execution:
            execution.run(STOP)
    lines = [r.getMessage() for r in caplog.records if r.name == "orchestration.master.progress"]
    assert lines and lines[-1].startswith("t = 2 s of 2 s (100.0 %)")


def test_fmus_that_cannot_roll_back_are_refused_before_loading(tmp_path):
    tiny = build_tiny_fmus(tmp_path)
    system = System()
    system.add_instance("src", tiny["source"])
    with pytest.raises(OrchestrationError, match="instance 'src' does not declare canGetAndSetFMUstate"):
        Execution(system, tolerance=1e-3)
