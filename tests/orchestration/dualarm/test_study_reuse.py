"""A study's worker keeps its loaded closed loop between runs: each run after the first resets it
(no FMU loaded, instantiated or freed again) and gives the row a fresh loop gives; a loop whose run
failed is thrown away; and the runs leave nothing behind in the worker's memory."""
from __future__ import annotations

import gc

import pytest

from orchestration.dualarm.study import execute as study_execute
from orchestration.dualarm.study.design import Run
from orchestration.master import instance as master_instance

VOLATILE = ("wall_time_s",)
RUNS = [Run(controller, (("plant.mu", mu), ("plant.noise_seed", seed)), 0, 2.2, 1e-3)
        for controller, mu, seed in [("fsmc", 0.3, 1), ("smc", 0.5, 2), ("fsmc", 0.5, 3), ("smc", 0.3, 1)]]
#: SMC with a gain that makes its torques diverge at once: a failed run
DIVERGING = Run("smc", (("controller.Gamma_smc", 1e7),), 0, 0.3, 1e-3)


def _stable(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in VOLATILE}


@pytest.fixture
def instantiations(monkeypatch):
    """How many FMU instances were created, from now on (a fresh kept loop to start with)."""
    study_execute.kept_loop().discard()
    count = []
    instantiate = master_instance.FmuInstance.instantiate
    monkeypatch.setattr(master_instance.FmuInstance, "instantiate",
                        lambda self, logging_on: count.append(self.name) or instantiate(self, logging_on))
    yield count
    study_execute.kept_loop().discard()


@pytest.mark.parametrize("runtime", ["python", "c"])
def test_the_kept_loop_is_reset_for_each_run_and_gives_the_fresh_loops_rows(fmu_dir, standalone_fmus, runtime,
                                                                           instantiations):
    kept = [study_execute.execute(run, fmu_dir, runtime=runtime) for run in RUNS]
    assert len(instantiations) == 3   # the first run's three FMUs, reset for the others
    fresh = []
    for run in RUNS:
        study_execute.kept_loop().discard()
        fresh.append(study_execute.execute(run, fmu_dir, runtime=runtime))
    assert all(row["status"] == "ok" for row in kept)
    assert [_stable(row) for row in kept] == [_stable(row) for row in fresh]
    assert len({row["max_e1_deg"] for row in kept}) == 4   # four runs indeed


def test_a_loop_whose_run_failed_is_thrown_away_and_the_next_run_builds_one_anew(fmu_dir, instantiations):
    first = study_execute.execute(RUNS[1], fmu_dir)
    loop = study_execute.kept_loop().execution
    failed = study_execute.execute(DIVERGING, fmu_dir)
    assert failed["status"] == "failed" and "CosimulationError" in failed["message"]
    assert loop.closed and study_execute.kept_loop().execution is None
    again = study_execute.execute(RUNS[1], fmu_dir)
    assert study_execute.kept_loop().execution is not loop and len(instantiations) == 9   # three loops
    assert _stable(again) == _stable(first)


def test_a_run_refused_before_the_loop_is_used_keeps_the_loop(fmu_dir, instantiations):
    study_execute.execute(RUNS[0], fmu_dir)
    loop = study_execute.kept_loop().execution
    refused = study_execute.execute(Run("fsmc", (("plant.k[1]", 1.5),), 0, 2.2, 1e-3), fmu_dir)
    assert refused["status"] == "failed" and "lies beyond the end of link 1" in refused["message"]
    study_execute.execute(RUNS[2], fmu_dir)
    assert study_execute.kept_loop().execution is loop and len(instantiations) == 3


def test_runs_leave_no_objects_behind(fmu_dir, instantiations):
    """pythonfmu 0.7.0 leaks, at every instantiation, the method-resolution list of the FMU's slave
    class (findClass, with the repr of each class in it): a worker that instantiated its FMUs for
    every run grew by three lists a run, and 4 kB."""
    def run(i):
        row = study_execute.execute(Run("smc", (("plant.mu", 0.3 + 1e-3 * i),), 0, 0.01, 1e-3), fmu_dir)
        assert row["status"] == "ok"

    def lists():
        gc.collect()
        return sum(isinstance(o, list) for o in gc.get_objects())

    for i in range(5):
        run(i)
    before = lists()
    for i in range(60):
        run(i)
    assert lists() - before < 20


def test_each_thread_of_a_worker_keeps_a_loop_of_its_own(fmu_dir, instantiations):
    """A worker of several threads (an existing cluster's, started with --nthreads 2) runs a run on
    each at once: they share no loop."""
    from concurrent.futures import ThreadPoolExecutor

    expected = [_stable(study_execute.execute(run, fmu_dir)) for run in RUNS]
    loops = set()

    def run(item):
        row = study_execute.execute(item, fmu_dir)
        loops.add(id(study_execute.kept_loop()))
        return _stable(row)

    with ThreadPoolExecutor(2) as pool:
        assert list(pool.map(run, RUNS)) == expected
    assert len(loops) == 2
