"""The study's tasks on a real LocalCluster of 2 worker processes: batches of runs, a batch whose
workers died rerun one run at a time, a signal never swallowed, the workers that took part counted."""
from __future__ import annotations

import gc
import os
import signal
import sys
from pathlib import Path

import pytest

from orchestration.dualarm.closed_loop import fmu_paths
from orchestration.dualarm.study.design import Study, parse_grid
from orchestration.dualarm.study.execute import execute
from orchestration.master import Interrupted, raise_interrupted

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def client(tmp_path_factory, fmu_dir):
    """A client of the study's LocalCluster of 2 workers (their temporary files in the test session's)."""
    import cloudpickle
    from distributed import Client

    from orchestration.dualarm.study.runner import local_cluster

    cluster = local_cluster(2, env={"TMPDIR": str(tmp_path_factory.mktemp("workers"))})
    client = Client(cluster)
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield client
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def shipment(fmu_dir):
    from orchestration.dualarm.study.shipping import FmuShipment, read_fmus

    return FmuShipment(read_fmus(fmu_paths(fmu_dir)))


def _dies_at_half(run, fmu_dir, worker=""):
    """A task that kills its worker process at mu = 0.5 (always), else runs the run."""
    if dict(run.values)["plant.mu"] == 0.5:
        os._exit(1)
    return execute(run, fmu_dir, worker)


def _runs(grid: str, stop: float = 0.3):
    return Study(grid=(parse_grid(grid),), controllers=("smc",), stop=stop).runs()


def test_runs_go_in_batches_and_a_batch_whose_workers_died_is_rerun_one_run_at_a_time(client, shipment):
    from orchestration.dualarm.study.runner import run_all

    runs = _runs("plant.mu=0.2,0.3,0.5,0.6,0.7,0.8,0.9,0.4,0.35")
    rows = []
    outcome = run_all(client, runs, shipment, rows.append, task=_dies_at_half, batch=3)
    by_mu = {r["plant.mu"]: r for r in rows}
    assert outcome.ran == len(rows) == 9 and sorted(by_mu) == sorted(dict(r.values)["plant.mu"] for r in runs)
    assert by_mu[0.5]["status"] == "failed" and by_mu[0.5]["message"].startswith(
        "KilledWorker: 2 worker processes died running it")
    assert [mu for mu, r in by_mu.items() if r["status"] != "ok"] == [0.5]   # its batch's others are ok
    # the workers whose rows came back, the one that died last running 0.5 counted too (which of them ran the
    # other runs, the replacement of the first to die or not, is the scheduler's choice)
    assert outcome.workers == len({r["worker"] for r in rows}) and by_mu[0.5]["worker"].startswith("tcp://")


def test_the_summary_counts_the_workers_that_took_part(client, shipment):
    from orchestration.dualarm.study.runner import run_all

    client.wait_for_workers(2, timeout=60)   # the dead ones of the test before replaced
    rows = []
    outcome = run_all(client, _runs("plant.mu=0.3"), shipment, rows.append)
    assert len(client.nthreads()) == 2 and outcome.workers == 1


def test_a_sigterm_during_a_garbage_collector_callback_is_not_swallowed(client, shipment):
    """Dask registers a gc callback (GCDiagnosis): a handler that raised there had its exception
    ignored, and the study went on until SIGKILL."""
    from orchestration.dualarm.study.runner import run_all

    armed = []

    def on_collection(phase, info):
        if armed and phase == "start":
            armed.clear()
            os.kill(os.getpid(), signal.SIGTERM)   # its handler runs here, inside the callback

    def on_row(row):
        rows.append(row)
        armed.append(True)
        gc.collect()

    rows = []
    before = signal.signal(signal.SIGTERM, raise_interrupted)   # as `dualarm` has it
    gc.callbacks.append(on_collection)
    try:
        outcome = run_all(client, _runs("plant.mu=0.2:0.6:30"), shipment, on_row, batch=1)
    finally:
        gc.callbacks.remove(on_collection)
        signal.signal(signal.SIGTERM, before)
    assert isinstance(outcome.interrupted, Interrupted) and outcome.interrupted.signal == signal.SIGTERM
    assert 0 < outcome.ran == len(rows) < 30


def test_the_local_clusters_workers_run_no_profiler(client):
    """Dask's statistical profiler samples a running run every 10 ms and keeps a profile a second
    for 1,000 s: a worker's RSS grew with it during a long study."""
    import dask

    assert set(client.run(lambda: dask.config.get("distributed.worker.profile.enabled")).values()) == {False}


def test_a_worker_freezes_what_it_holds_after_its_first_run(client, shipment):
    """A full collection walked the whole heap (the FMUs' Python, Dask's state) every ~15 runs,
    55 ms each: after its first run a worker moves it all to the permanent generation."""
    from orchestration.dualarm.study.runner import run_all

    rows = []
    run_all(client, _runs("plant.mu=0.2:0.6:4"), shipment, rows.append, batch=1)
    ran = sorted({r["worker"] for r in rows})
    assert min(client.run(gc.get_freeze_count, workers=ran).values()) > 1000
