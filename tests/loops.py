"""The master's two stepping loops in the tests: a system run by the Python loop and by the compiled
loop (:func:`by_both_loops`), to compare them. Not a conftest: the test modules import it by name."""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from orchestration.master import CosimulationError, Execution, TimeSeriesRecorder


class Outcome(NamedTuple):
    rows: np.ndarray           # the recorder's result
    values: dict               # storage -> the bytes of the Signals array at the end
    steps: int
    ended_by: str | None
    error: CosimulationError | None
    execution: Execution


def by_both_loops(make_system: Callable, stop: float, variables=None, **options) -> dict[str, Outcome]:
    """loop ("python", "compiled") -> the Outcome of ``make_system()`` run to ``stop`` by it, every
    variable in ``variables`` (default: every output) recorded; the compiled loop must have run steps,
    with ``threads=2`` some of them on two threads (the recorder then of 2 rows, growing: the first
    stretch, on one thread, balances the FMUs, and ends after a step)."""
    outcomes = {}
    threads = options.get("threads", 1)
    for loop in ("python", "compiled"):
        recorder = TimeSeriesRecorder(variables, capacity=2 if threads == 2 else 1024)
        execution = Execution(make_system(), observers=[recorder], loop=loop, **options)
        error = None
        try:
            with execution:
                execution.run(stop)
        except CosimulationError as exc:
            error = exc
        if loop == "compiled":
            assert execution.compiled is not None and execution.compiled.steps_run > 0
            assert (execution.compiled.parallel_steps > 0) == (threads == 2)
        values = {storage: array.tobytes() for storage, array in execution.signals.arrays.items()}
        outcomes[loop] = Outcome(recorder.result(), values, execution.step_count, execution.ended_by, error, execution)
    return outcomes


def assert_same(outcomes: dict[str, Outcome]) -> None:
    """The two loops recorded the same rows bit for bit, ended with the same values, steps, end and error."""
    python, compiled = outcomes["python"], outcomes["compiled"]
    assert python.rows.dtype == compiled.rows.dtype and len(python.rows) == len(compiled.rows)
    assert python.rows.tobytes() == compiled.rows.tobytes()
    assert python.values == compiled.values
    assert (python.steps, python.ended_by) == (compiled.steps, compiled.ended_by)
    assert (python.error is None) == (compiled.error is None)
    if python.error is not None:
        first, second = python.error, compiled.error
        assert (type(second), str(second), second.instance, second.function, second.status, second.time,
                second.messages) == (type(first), str(first), first.instance, first.function, first.status,
                                     first.time, first.messages)
