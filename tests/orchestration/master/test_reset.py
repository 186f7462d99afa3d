"""Execution.reset: a run after fmi2Reset/fmi3Reset, its start values set again, gives the numbers of
a fresh Execution bit for bit, with the project's closed loop of each runtime and FMI version."""
from __future__ import annotations

import numpy as np
import pytest

from orchestration.dualarm.closed_loop import closed_loop
from orchestration.dualarm.settings import parse_settings
from orchestration.master import Execution, OrchestrationError, StartValueError, TimeSeriesRecorder

STOP = 2.5  # past the grip at 2 s
FIRST = parse_settings(["plant.noise_std=1.0", "plant.noise_seed=3", "plant.mu=0.5"])
SECOND = parse_settings(["plant.noise_std=0.5", "plant.load_mass_final=2.5", "controller.lambda_smc=3"])


def _run(execution: Execution, recorder: TimeSeriesRecorder) -> np.ndarray:
    execution.run(STOP)
    return recorder.result()


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("runtime", ["python", "c"])
def test_a_reset_run_equals_a_fresh_run_bit_for_bit(fmu_dir, fmi3_fmus, standalone_fmus, fmi, runtime):
    first = closed_loop(fmu_dir, "fsmc", FIRST, fmi=fmi, runtime=runtime)
    second = closed_loop(fmu_dir, "smc", SECOND, fmi=fmi, runtime=runtime)
    fresh_recorder = TimeSeriesRecorder()
    with Execution(second, 0.0, 1e-3, observers=[fresh_recorder], stop=STOP) as fresh:
        expected = _run(fresh, fresh_recorder)
    recorder = TimeSeriesRecorder()
    with Execution(first, 0.0, 1e-3, observers=[recorder], stop=STOP) as execution:
        before = _run(execution, recorder)
        loaded = {name: instance.fmu for name, instance in execution._instances.items()}
        execution.reset(second.start_values)
        again = _run(execution, recorder)
        assert {name: instance.fmu for name, instance in execution._instances.items()} == loaded  # not reloaded
        execution.reset()  # the start values it was created with
        _same(_run(execution, recorder), before)
    _same(again, expected)
    assert again.size == 2501
    assert not np.array_equal(before["plant.theta[1]"], again["plant.theta[1]"])  # another run indeed


def _same(a: np.ndarray, b: np.ndarray) -> None:
    assert a.dtype.names == b.dtype.names and a.size == b.size
    assert [name for name in a.dtype.names if not np.array_equal(a[name], b[name])] == []


def test_reset_checks_the_start_values_and_refuses_a_closed_execution(fmu_dir):
    system = closed_loop(fmu_dir, "fsmc")
    recorder = TimeSeriesRecorder(["plant.theta[1]"])
    execution = Execution(system, 0.0, 1e-3, observers=[recorder], stop=0.01)
    execution.run(0.01)
    with pytest.raises(StartValueError, match="plant.theta"):
        execution.reset({"plant.theta[1]": 1.0})  # an output
    assert execution.initialized  # left as it was
    execution.reset()
    assert not execution.initialized and execution.step_count == 0
    execution.run(0.01)
    assert len(recorder) == 11
    execution.close()
    with pytest.raises(OrchestrationError, match="cannot reset a closed execution"):
        execution.reset()
