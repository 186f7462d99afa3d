"""The study's runs on Dask distributed: a local cluster of worker processes, or an existing one.

Runs go to the workers in batches (:func:`runs_per_task`), one task each,
:func:`.shipping.run_in_worker`: the runs one after the other in a worker process (one thread per
worker: the FMUs are Python, so more threads would only share one interpreter), which keeps its
loaded closed loop between them (:class:`.execute.KeptLoop`). The FMUs reach the workers with a
worker plugin (:mod:`.shipping`). The client submits the batches as the workers take them, a few
per worker thread ahead (:data:`TASKS_AHEAD`), and the scheduler hands each worker thread the one
it runs and the next (:data:`WORKER_SATURATION`): a worker never waits for its next task.

Failures, by Dask's own machinery:

- a run that fails (an FMU error, a refused start value) returns its failed row: the task
  succeeds, and nothing is retried (the run would fail the same way again);
- a worker process that dies (a crash in native code, the memory limit) is restarted by its
  nanny, and the scheduler gives its tasks to a worker again (the one it ran and the one it held
  next: the scheduler counts the death against both). A task whose worker died twice
  (``distributed.scheduler.allowed-failures`` = 1: :data:`ALLOWED_FAILURES`) is rerun one run at a
  time, each run alone in the cluster (no other rerun beside it, ahead of the batches); a run
  whose worker died twice so is a failed row with the reason (``KilledWorker``).

Ctrl-C or SIGTERM sets a flag that the loop collecting the rows checks (a signal handler that
raised could be swallowed: by a garbage collector's callback of Dask's, for one); it cancels the
runs not finished and returns what finished; the caller writes it. A second signal raises at once.
"""
from __future__ import annotations

import collections
import dataclasses
import logging
import math
import os
import time
from contextlib import contextmanager
from typing import Callable, Iterator, Sequence

import dask
from distributed import Client, KilledWorker, LocalCluster, as_completed
from distributed.utils import get_mp_context

from orchestration.master.interrupt import Interrupted, deferred_interrupt

from .design import Run
from . import forking
from .execute import execute
from .progress import StudyProgress
from .rows import row
from .shipping import FmuShipment, run_in_worker

__all__ = ["ALLOWED_FAILURES", "WORKER_SATURATION", "TASKS_AHEAD", "TASK_STEPS", "TASKS_PER_THREAD",
           "SCHEDULER_SETTINGS", "default_workers", "local_cluster", "connect", "runs_per_task", "run_all", "Outcome"]

logger = logging.getLogger("dualarm.study")

#: How many times a task may be on a worker that dies before the scheduler gives up on it: once
#: retried. A batch given up is rerun one run at a time, each run as many times.
ALLOWED_FAILURES = 1
#: Tasks a worker thread is given at a time: the one it runs and the next, so that no worker waits
#: for a task's round trip between two (Dask queues tasks so only when they are more than twice the
#: cluster's threads; a smaller study's tasks are handed out at once).
WORKER_SATURATION = 2.0
#: Tasks the client keeps submitted per worker thread: the two a worker holds and one the
#: scheduler has ready for it.
TASKS_AHEAD = 3
#: A batch's steps, about: a quarter of a second of a worker's time at ~12 us a step, so that what a
#: task costs Dask (a few ms) is small beside it, and the study's last tasks still spread over
#: every worker.
TASK_STEPS = 20_000
#: Tasks per worker thread at least, so that the workers finish together.
TASKS_PER_THREAD = 8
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
    whose scheduler retries a run once after its worker died (:data:`ALLOWED_FAILURES`), and whose
    workers run no statistical profiler (Dask's dashboard shows no profile of them).

    The worker processes are forked from a fork server (where the platform has one) that imported
    :data:`.forking.PRELOAD` once: a worker, and the replacement of one that died, starts without
    importing Dask, numpy and a run's modules again, as a spawned process does
    (:func:`.forking.start` starts it ahead of the cluster). The nannies read that
    setting (``distributed.worker.multiprocessing-method``) at every (re)start, and pass the
    configuration on as it is then, so it and the profiler's are set for the process, not only
    while the cluster is made.
    """
    _fork_workers()
    # no statistical profiler in the workers: it samples the running run's stack every 10 ms and keeps a
    # profile a second for 1,000 s, which a worker's RSS showed as growth; for the process, as the fork server:
    # a nanny restarting its worker passes on the configuration as it is then
    dask.config.set({"distributed.worker.profile.enabled": False})
    settings = {f"distributed.scheduler.{name}": value for name, (_, value) in SCHEDULER_SETTINGS.items()}
    with dask.config.set(settings):
        # the scheduler's HTTP server (the dashboard, if bokeh is installed) on a free port of this machine's
        # loopback, not on Dask's default 8787, which another cluster may hold
        return LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                            dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR, **options)


def _fork_workers() -> None:
    """Have the nannies fork their workers from a fork server, where the platform has one, that
    imports :data:`.forking.PRELOAD` before it forks the first."""
    if forking.available():
        dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"})
        get_mp_context()          # Dask sets its own modules to preload at its first call, once:
        forking.set_preload()     # these replace them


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


def runs_per_task(runs: Sequence[Run], threads: int) -> int:
    """How many runs a task takes: about :data:`TASK_STEPS` steps, and at least
    :data:`TASKS_PER_THREAD` tasks a worker thread."""
    if not runs:
        return 1
    steps = max(max(run.stop / run.step for run in runs), 1.0)
    return max(1, min(math.ceil(TASK_STEPS / steps), len(runs) // (max(threads, 1) * TASKS_PER_THREAD)))


def _failed_row(run: Run, future) -> dict:
    """The row of a run rerun alone whose task raised: its worker died too often, or the task failed."""
    exc = future.exception()
    if isinstance(exc, KilledWorker):
        last = exc.last_worker.address
        return row(run, "failed", f"KilledWorker: {ALLOWED_FAILURES + 1} worker processes died running it (the last "
                                  f"{last}): a crash in native code or the memory limit?", worker=last)
    return row(run, "failed", f"{type(exc).__name__}: {exc}")


@dataclasses.dataclass
class Outcome:
    """What :func:`run_all` did: ``ran`` rows finished, in ``elapsed`` seconds from the first
    submission, on ``workers`` worker processes (those whose rows came back, a replacement of one
    that died counted too); ``interrupted`` the KeyboardInterrupt that stopped it, if one did."""

    ran: int
    elapsed: float
    workers: int
    interrupted: KeyboardInterrupt | None = None


class _Submitter:
    """The tasks of a study: batches of runs, then the runs of a batch given up, one at a time."""

    def __init__(self, client: Client, runs: Sequence[Run], shipment: FmuShipment, task: Callable, size: int):
        self.client, self.shipment, self.task = client, shipment, task
        self.batches = collections.deque(runs[i:i + size] for i in range(0, len(runs), size))
        self.alone: collections.deque[Run] = collections.deque()
        self.running: dict = {}   # future -> (its runs, rerun alone?)
        self.pending = as_completed()
        self._threads, self._asked = 1, -math.inf

    def threads(self) -> int:
        """The cluster's worker threads (asked at most once a second: a cluster may grow)."""
        if time.perf_counter() - self._asked >= 1.0:
            self._threads, self._asked = max(sum(self.client.nthreads().values()), 1), time.perf_counter()
        return self._threads

    def _submit(self, runs: Sequence[Run], alone: bool) -> None:
        prefix = f"dualarm-{self.shipment.digest[:8]}-{runs[0].run_id}"
        key = f"{prefix}-alone" if alone else f"{prefix}-{len(runs)}"
        future = self.client.submit(run_in_worker, self.task, list(runs), self.shipment.name, key=key,
                                    priority=1 if alone else 0, pure=False)
        self.running[future] = (runs, alone)
        self.pending.add(future)

    def top_up(self) -> None:
        """Submit batches up to :data:`TASKS_AHEAD` a worker thread, and the next run to rerun alone
        if none is running."""
        if self.alone and not any(alone for _, alone in self.running.values()):
            self._submit([self.alone.popleft()], alone=True)
        while self.batches and len(self.running) < TASKS_AHEAD * self.threads():
            self._submit(self.batches.popleft(), alone=False)

    def finished(self) -> list[dict]:
        """The rows of the tasks finished since the last call; a batch given up goes to be rerun."""
        rows = []
        for future in self.pending.next_batch(block=False):
            runs, alone = self.running.pop(future)
            if future.status == "finished":
                rows += future.result()
            elif alone:
                rows.append(_failed_row(runs[0], future))
            else:
                logger.warning("a task of %d run(s) from %s was on %d workers that died: its runs are rerun one "
                               "at a time", len(runs), runs[0].run_id, ALLOWED_FAILURES + 1)
                self.alone.extend(runs)
            future.release()
        return rows

    @property
    def done(self) -> bool:
        return not (self.batches or self.alone or self.running)

    def cancel(self) -> None:
        self.client.cancel(list(self.running))


def run_all(client: Client, runs: Sequence[Run], shipment: FmuShipment, on_row: Callable[[dict], None], *,
            task: Callable = execute, progress: StudyProgress | None = None,
            checkpoint: Callable[[], None] = lambda: None, checkpoint_every: float = 10.0,
            batch: int | None = None) -> Outcome:
    """Run ``runs`` on the client's cluster, ``batch`` runs a task (default :func:`runs_per_task`);
    ``on_row(row)`` for each as it finishes, ``checkpoint()`` after the first row and then every
    ``checkpoint_every`` seconds while new rows came."""
    client.register_plugin(shipment)
    nthreads = client.nthreads()
    size = batch or runs_per_task(runs, sum(nthreads.values()))
    logger.info("%d runs on %d workers (scheduler %s), %d a task", len(runs), len(nthreads), client.scheduler.address,
                size)
    started = time.perf_counter()
    tasks = _Submitter(client, runs, shipment, task, size)
    progress = progress or StudyProgress(len(runs), bar=False, interval=float("inf"))
    ran, unsaved, saved, workers = 0, False, -math.inf, set()
    with deferred_interrupt("once the rows that came back are taken") as interrupted:
        try:
            while not tasks.done:
                if interrupted:
                    raise Interrupted(interrupted[0])
                tasks.top_up()
                done = tasks.finished()
                for finished in done:
                    on_row(finished)
                    ran += 1
                    unsaved = True
                    workers.add(finished["worker"])
                    progress.finished(finished["status"] == "ok")
                progress.tick()
                if unsaved and time.perf_counter() - saved >= checkpoint_every:
                    checkpoint()
                    unsaved, saved = False, time.perf_counter()
                if not done:
                    time.sleep(0.02)
        except KeyboardInterrupt as exc:
            interrupted.clear()   # handled here: the caller writes what finished
            tasks.cancel()
            return Outcome(ran, time.perf_counter() - started, len(workers - {""}), exc)
        finally:
            progress.close()
    return Outcome(ran, time.perf_counter() - started, len(workers - {""}))
