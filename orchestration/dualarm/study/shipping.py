"""The FMUs shipped to the workers: built once by the client, their bytes sent to every worker.

A Dask worker plugin (:class:`FmuShipment`) carries the files. The scheduler keeps it and runs
its ``setup`` on every worker there is and on every worker that joins later, the replacement of
a worker that died included; ``setup`` writes the files into the worker's own local directory
(``Worker.local_directory``, on the worker's machine) and checks their SHA-256. So a cluster
whose workers share no file system with the client runs exactly the FMUs the client built, and
the table records which (:func:`digest`).

Why not build the FMUs on each worker from the installed package? Every worker would need a C
compiler for the status shim (without one, an FMU ships pythonfmu's plain library and behaves
differently on bad input), each build costs seconds per worker, a worker with another checkout
of the project would silently run another model, and ``--fmus DIR`` (FMUs of the same interface
that are not the package's) could not be run at all. The workers still need the project
installed, for the few functions a run calls (the closed loop, the summary).
"""
from __future__ import annotations

import gc
import hashlib
import logging
import os
import signal
import threading
from pathlib import Path
from typing import Callable, Mapping, Sequence

from distributed import WorkerPlugin, get_worker

from .rows import row

__all__ = ["FmuShipment", "digest", "read_fmus", "run_in_worker"]


def digest(files: Mapping[str, bytes]) -> str:
    """The SHA-256 of a set of files (their names and bytes, in name order)."""
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return h.hexdigest()


def read_fmus(paths: Mapping[str, Path]) -> dict[str, bytes]:
    """The bytes of the FMU files, by file name."""
    return {Path(p).name: Path(p).read_bytes() for p in paths.values()}


class FmuShipment(WorkerPlugin):
    """Write the FMU files into each worker's local directory (``setup`` runs on every worker).

    Parameters
    ----------
    files
        File name -> bytes of the FMUs.
    ignore_sigint
        Let the workers ignore SIGINT: for a local cluster, whose worker processes share the
        terminal's process group, so that Ctrl-C stops the study through the client (which
        writes the finished rows and closes the cluster) rather than killing the workers first.
    """

    idempotent = True  # registering the same shipment again changes nothing

    def __init__(self, files: Mapping[str, bytes], ignore_sigint: bool = False):
        self.files = dict(files)
        self.digest = digest(self.files)
        self.ignore_sigint = ignore_sigint
        self.folder: Path | None = None

    @property
    def name(self) -> str:
        return f"dualarm-fmus-{self.digest[:16]}"

    def setup(self, worker) -> None:
        if self.ignore_sigint and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        # the FMUs' messages of a failed run are in its row (the master's error keeps the last ones):
        # a worker does not print them too
        logging.getLogger("orchestration.master.fmu").setLevel(logging.CRITICAL)
        folder = Path(worker.local_directory) / self.name
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in self.files.items():
            path = folder / name
            if path.exists() and path.read_bytes() == data:
                continue
            temporary = folder / f".{name}.{os.getpid()}.tmp"
            temporary.write_bytes(data)
            os.replace(temporary, path)
        written = {name: (folder / name).read_bytes() for name in self.files}
        if digest(written) != self.digest:
            raise RuntimeError(f"the FMUs written to {folder} do not match the client's (SHA-256 {self.digest})")
        self.folder = folder


def run_in_worker(task: Callable, runs: Sequence, plugin_name: str) -> list[dict]:
    """The task of a batch of runs: ``task(run, fmu_dir, worker=address)`` for each, with this
    worker's shipped FMUs, one after the other (the worker keeps its loaded loop between them:
    :class:`~.execute.KeptLoop`); their rows. A run whose ``task`` raises is a failed row, the
    others of the batch still run.

    Here, not with the client's side (:mod:`.runner`), so that a worker imports neither the
    table's file formats nor the progress display.
    """
    worker = get_worker()
    plugin = worker.plugins.get(plugin_name)
    if plugin is None or plugin.folder is None:
        raise RuntimeError(f"worker {worker.address} has no FMUs (plugin {plugin_name!r} not set up)")
    rows = []
    for run in runs:
        try:
            rows.append(task(run, plugin.folder, worker=worker.address))
        except Exception as exc:
            rows.append(row(run, "failed", f"{type(exc).__name__}: {exc}", worker=worker.address))
        _freeze_once()
    return rows


_frozen: list[bool] = []


def _freeze_once() -> None:
    """After a worker's first run, once: collect, then move every object there is (the FMUs' Python
    modules, Dask's state) to the garbage collector's permanent generation (``gc.freeze``). Each
    run leaves a few thousand objects that live long enough to count towards a full collection,
    and one came every ~15 runs of 3 s and walked the whole heap, 55 ms: 6.5 % of a worker's time.
    (A loop thrown away after a failure was frozen with the rest: what cycles it had stay.)"""
    if not _frozen:
        _frozen.append(True)
        gc.collect()
        gc.freeze()
