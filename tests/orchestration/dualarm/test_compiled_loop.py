"""The dual-arm closed loop stepped by the compiled loop equals the Python loop bit for bit (issue 21,
item 1): both FMU runtimes, FMI 2.0, 3.0 and mixed systems, Gauss-Seidel and Jacobi, every output
recorded; and a plant that fails mid-run fails both alike, with the same rows."""

import pytest
from loops import assert_same, by_both_loops

from orchestration.dualarm.closed_loop import closed_loop
from orchestration.dualarm.settings import parse_settings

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


def both_loops(fmu_dir, kind, algorithm, stop, settings=(), threads=1):
    fmi, runtime = KINDS[kind]
    outcomes = by_both_loops(lambda: closed_loop(fmu_dir, "fsmc", parse_settings(settings), fmi=fmi, runtime=runtime),
                             stop, step=1e-3, algorithm=algorithm, threads=threads)
    assert outcomes["compiled"].execution.compiled.threads == threads
    return outcomes


@pytest.mark.parametrize("algorithm, threads", [("gauss-seidel", 1), ("jacobi", 1), ("gauss-seidel", 2),
                                                ("jacobi", 2)])
@pytest.mark.parametrize("kind", KINDS)
def test_the_compiled_loop_gives_the_python_loops_rows_and_values_bit_for_bit(fmus, kind, algorithm, threads):
    """On two threads too: the doSteps (and Jacobi's gets and sets) by two threads, each FMU always by the same one."""
    outcomes = both_loops(fmus, kind, algorithm, 1.0, threads=threads)
    assert_same(outcomes)
    rows = outcomes["compiled"].rows
    assert len(rows) == 1001 and len(rows.dtype.names) > 20 and outcomes["compiled"].error is None


@pytest.mark.parametrize("kind, algorithm, threads", [("pythonfmu FMI 2.0", "gauss-seidel", 1),
                                                      ("standalone FMI 3.0", "gauss-seidel", 1),
                                                      ("pythonfmu FMI 2.0", "jacobi", 2),
                                                      ("mixed", "gauss-seidel", 2),
                                                      ("standalone FMI 3.0", "jacobi", 2)])
def test_a_plant_that_fails_mid_run_fails_both_loops_alike(fmus, kind, algorithm, threads):
    """Noise of 1e6 N m drives the state to infinity: the plant's doStep fails at t = 0.044 (Jacobi: 0.009)."""
    outcomes = both_loops(fmus, kind, algorithm, 1.0, ["plant.noise_std=1e6"], threads)
    assert_same(outcomes)
    rows, _, steps, _, error, _ = outcomes["compiled"]
    failing = {"gauss-seidel": 44, "jacobi": 9}[algorithm]   # the step whose doStep fails
    assert error is not None and error.instance == "plant" and error.time == pytest.approx(failing * 1e-3)
    assert len(rows) == failing + 1 and steps == failing
