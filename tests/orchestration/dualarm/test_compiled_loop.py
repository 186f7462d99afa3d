"""The dual-arm closed loop stepped by the compiled loop equals the Python loop bit for bit (issue 21,
item 1): both FMU runtimes, FMI 2.0, 3.0 and mixed systems, Gauss-Seidel and Jacobi, every output
recorded; and a plant that fails mid-run fails both alike, with the same rows."""

import pytest

from orchestration.dualarm.closed_loop import closed_loop
from orchestration.dualarm.settings import parse_settings
from orchestration.master import CosimulationError, Execution, TimeSeriesRecorder

#: Kinds of the three FMUs: (fmi, runtime), each a version or runtime for all, or per instance.
KINDS = {
    "pythonfmu FMI 2.0": (2, "python"),
    "standalone FMI 2.0": (2, "c"),
    "pythonfmu FMI 3.0": (3, "python"),
    "standalone FMI 3.0": (3, "c"),
    "mixed": ({"plant": 3, "controller": 2, "trajectory": 3}, {"plant": "c", "controller": "python",
                                                                "trajectory": "c"}),
}


@pytest.fixture(scope="module")
def fmus(fmu_dir, fmi3_fmus, standalone_fmus):
    return fmu_dir


def both_loops(fmu_dir, kind, algorithm, stop, settings=()):
    """loop -> (rows, the final values, steps, error or None)."""
    fmi, runtime = KINDS[kind]
    outcomes = {}
    for loop in ("python", "compiled"):
        recorder = TimeSeriesRecorder()   # every output
        system = closed_loop(fmu_dir, "fsmc", parse_settings(settings), fmi=fmi, runtime=runtime)
        execution = Execution(system, step=1e-3, algorithm=algorithm, observers=[recorder], loop=loop)
        error = None
        try:
            with execution:
                execution.run(stop)
        except CosimulationError as exc:
            error = exc
        values = {s: a.tobytes() for s, a in execution.signals.arrays.items()}
        if loop == "compiled":
            assert execution.compiled is not None and execution.compiled.steps_run > 0
        outcomes[loop] = (recorder.result(), values, execution.step_count, error)
    return outcomes


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("kind", KINDS)
def test_the_compiled_loop_gives_the_python_loops_rows_and_values_bit_for_bit(fmus, kind, algorithm):
    outcomes = both_loops(fmus, kind, algorithm, 1.0)
    (rows, values, steps, _), (rows2, values2, steps2, _) = outcomes.values()
    assert len(rows) == 1001 and len(rows.dtype.names) > 20
    assert rows.dtype == rows2.dtype and rows.tobytes() == rows2.tobytes()
    assert values == values2 and steps == steps2 == 1000


@pytest.mark.parametrize("kind", ["pythonfmu FMI 2.0", "standalone FMI 3.0"])
def test_a_plant_that_fails_mid_run_fails_both_loops_alike(fmus, kind):
    """Noise of 1e6 N m drives the state to infinity: the plant's doStep fails at t = 0.044."""
    outcomes = both_loops(fmus, kind, "gauss-seidel", 1.0, ["plant.noise_std=1e6"])
    (rows, values, steps, error), (rows2, values2, steps2, error2) = outcomes.values()
    assert error is not None and error.instance == "plant" and error.time == pytest.approx(0.044)
    assert (type(error2), str(error2), error2.status, error2.time, error2.messages) == (
        type(error), str(error), error.status, error.time, error.messages)
    assert len(rows) == 45 and rows.tobytes() == rows2.tobytes()
    assert values == values2 and steps == steps2 == 44
