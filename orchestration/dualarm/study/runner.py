"""The study's runs on Dask distributed: a local cluster of worker processes, or an existing one.

Each run is one task, :func:`.shipping.run_in_worker`: one Execution in a worker process (one thread per
worker: the FMUs are Python, so more threads would only share one interpreter). The FMUs reach
the workers with a worker plugin (:mod:`.shipping`).

Failures, by Dask's own machinery:

- a run that fails (an FMU error, a refused start value) returns its failed row: the task
  succeeds, and nothing is retried (the run would fail the same way again);
- a worker process that dies (a crash in native code, the memory limit) is restarted by its
  nanny, and the scheduler gives the run it was running to a worker again; if that worker dies
  too, the scheduler gives up (``distributed.scheduler.allowed-failures`` = 1:
  :data:`ALLOWED_FAILURES`) and the run is a failed row with the reason (``KilledWorker``).

Ctrl-C or SIGTERM (a ``KeyboardInterrupt`` in the main thread) cancels the runs not finished
and returns what finished; the caller writes it.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import multiprocessing
import os
import time
from contextlib import contextmanager
from typing import Callable, Iterator, Sequence

import dask
from distributed import Client, KilledWorker, LocalCluster, as_completed

from .design import Run
from .execute import execute
from .progress import StudyProgress
from .rows import row
from .shipping import FmuShipment, run_in_worker

__all__ = ["ALLOWED_FAILURES", "WORKER_SATURATION", "SCHEDULER_SETTINGS", "default_workers", "local_cluster",
           "connect", "run_all", "Outcome"]

logger = logging.getLogger("dualarm.study")

#: How many times a run may be on a worker that dies before it is a failed row: once retried.
ALLOWED_FAILURES = 1
#: Tasks a worker thread is given at a time: one, the run it runs. With more (Dask's default is
#: 1.1, i.e. two for a thread), a run waiting on a worker that dies would count that death
#: against itself, and could be recorded as failed for another run's crash. (Dask queues tasks
#: so only when they are more than twice the cluster's threads; a smaller study's runs are
#: handed out at once.)
WORKER_SATURATION = 1.0
#: The scheduler settings the study relies on (``distributed.scheduler.*``), as the Scheduler
#: object has them.
SCHEDULER_SETTINGS = {"allowed-failures": ("allowed_failures", ALLOWED_FAILURES),
                      "worker-saturation": ("WORKER_SATURATION", WORKER_SATURATION)}


def default_workers() -> int:
    """As many workers as this process may use cores."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover (not Linux)
        return os.cpu_count() or 1


def local_cluster(workers: int | None = None, **options) -> LocalCluster:
    """A LocalCluster of ``workers`` processes (default :func:`default_workers`), one thread each,
    whose scheduler retries a run once after its worker died (:data:`ALLOWED_FAILURES`).

    The worker processes are forked from a fork server (where the platform has one) that imported
    Dask and numpy once: a worker, and the replacement of one that died, starts without importing
    them, nor the command line's modules, again as a spawned process does. The nannies read that
    setting (``distributed.worker.multiprocessing-method``) at every (re)start, so it is set for
    the process, not only while the cluster is made.
    """
    if "forkserver" in multiprocessing.get_all_start_methods():
        dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"})
    settings = {f"distributed.scheduler.{name}": value for name, (_, value) in SCHEDULER_SETTINGS.items()}
    with dask.config.set(settings):
        # the scheduler's HTTP server (the dashboard, if bokeh is installed) on a free port of this machine's
        # loopback, not on Dask's default 8787, which another cluster may hold
        return LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                            dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR, **options)


@contextmanager
def connect(scheduler: str | None = None, workers: int | None = None) -> Iterator[Client]:
    """A client of the scheduler at ``scheduler``, else of a new :func:`local_cluster` (closed
    afterwards)."""
    if not logger.isEnabledFor(logging.DEBUG):  # Dask's INFO lines (workers starting, closing): only with -v
        logging.getLogger("distributed").setLevel(logging.WARNING)
    cluster = local_cluster(workers) if scheduler is None else None
    try:
        client = Client(cluster if cluster is not None else scheduler, timeout="20s")
    except BaseException:
        if cluster is not None:
            cluster.close()
        raise
    try:
        if cluster is None:
            _check_scheduler(client, scheduler)
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _check_scheduler(client: Client, address: str) -> None:
    """Warn if an existing scheduler is not set up as the study's own cluster is."""
    def settings(dask_scheduler):
        return {name: getattr(dask_scheduler, attribute, None) for name, (attribute, _) in SCHEDULER_SETTINGS.items()}

    try:
        found = client.run_on_scheduler(settings)
    except Exception:  # the scheduler may refuse to run functions; its settings are its own
        return
    for name, (_, wanted) in SCHEDULER_SETTINGS.items():
        if found.get(name) != wanted:
            variable = f"DASK_DISTRIBUTED__SCHEDULER__{name.upper().replace('-', '_')}"
            logger.warning("the scheduler at %s has distributed.scheduler.%s = %s, the study's own cluster %s (start "
                           "the scheduler with %s=%s for the same retries after a worker died; docs/studies.md)",
                           address, name, found.get(name), wanted, variable, wanted)


def _failed_row(run: Run, future) -> dict:
    """The row of a task that raised: its worker died too often, or the task itself failed."""
    exc = future.exception()
    if isinstance(exc, KilledWorker):
        last = exc.last_worker.address
        return row(run, "failed", f"KilledWorker: {ALLOWED_FAILURES + 1} worker processes died running it (the last "
                                  f"{last}): a crash in native code or the memory limit?", worker=last)
    return row(run, "failed", f"{type(exc).__name__}: {exc}")


@dataclasses.dataclass
class Outcome:
    """What :func:`run_all` did: ``ran`` rows finished, in ``elapsed`` seconds from the first
    submission; ``interrupted`` the KeyboardInterrupt that stopped it, if one did."""

    ran: int
    elapsed: float
    workers: int
    interrupted: KeyboardInterrupt | None = None


def run_all(client: Client, runs: Sequence[Run], shipment: FmuShipment, on_row: Callable[[dict], None], *,
            task: Callable = execute, progress: StudyProgress | None = None,
            checkpoint: Callable[[], None] = lambda: None, checkpoint_every: float = 10.0) -> Outcome:
    """Run ``runs`` on the client's cluster; ``on_row(row)`` for each as it finishes, ``checkpoint()``
    after the first row and then every ``checkpoint_every`` seconds while new rows came."""
    client.register_plugin(shipment)
    workers = len(client.nthreads())
    logger.info("%d runs on %d workers (scheduler %s)", len(runs), workers, client.scheduler.address)
    started = time.perf_counter()
    # one graph: the scheduler sees every run at once (more than twice the threads: it queues them
    # and hands a worker one at a time). The key: the run's id and the FMUs' (the same run of other
    # FMUs is another task)
    keys = [f"dualarm-{shipment.digest[:8]}-{run.run_id}" for run in runs]
    submitted = client.map(run_in_worker, [task] * len(runs), runs, [shipment.name] * len(runs), key=keys)
    futures = dict(zip(submitted, runs))
    pending = as_completed(futures)
    progress = progress or StudyProgress(len(runs), bar=False, interval=float("inf"))
    ran, unsaved, saved = 0, False, -math.inf
    try:
        while not pending.is_empty():
            batch = pending.next_batch(block=False)
            for future in batch:
                run = futures.pop(future)
                done = future.result() if future.status == "finished" else _failed_row(run, future)
                future.release()
                on_row(done)
                ran += 1
                unsaved = True
                progress.finished(done["status"] == "ok")
            progress.tick()
            if unsaved and time.perf_counter() - saved >= checkpoint_every:
                checkpoint()
                unsaved, saved = False, time.perf_counter()
            if not batch:
                time.sleep(0.05)
    except KeyboardInterrupt as exc:
        client.cancel(list(futures))
        return Outcome(ran, time.perf_counter() - started, workers, exc)
    finally:
        progress.close()
    return Outcome(ran, time.perf_counter() - started, workers)
