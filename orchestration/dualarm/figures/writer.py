"""Writing the figures, in worker processes while the caller goes on.

Matplotlib takes several times longer to draw the eight figures than the co-simulations take to
run. :class:`FigureWriter` draws them in other processes (as many as there are free cores, up to
:data:`MAX_WORKERS`): ``dualarm simulate`` starts one before its first run, so its workers load
matplotlib and the fonts while the MIMO-FSMC runs, and draw the figures that show that controller
alone while the SMC runs (:meth:`FigureWriter.start`); :meth:`FigureWriter.finish` then draws the
rest, the calling process taking from the back of the list the figures no worker has taken yet.
A figure is the same file, byte for byte, whichever process draws it.
"""
from __future__ import annotations

import collections
import logging
import os
import signal
import threading
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from pathlib import Path
from typing import Mapping

import numpy as np

from . import data
from .data import NAMES, REQUIRED, FigureParameters

__all__ = ["MAX_WORKERS", "ONE_CONTROLLER", "figure_inputs", "default_workers", "FigureWriter"]

log = logging.getLogger(__name__)

#: At most this many worker processes draw figures (each holds matplotlib, some 150 MB).
MAX_WORKERS = 3
#: The figures that show only one controller's result (the MIMO-FSMC's if there is one), the
#: slowest to draw first: the workers take them from the front, the caller from the back, and
#: where the two meet, at the end, are the quick ones.
ONE_CONTROLLER = ("fig12_lyapunov", "fig10_torques", "fig05_load_and_noise", "fig07_angles", "fig09_forces",
                  "fig06_tip_paths")


def figure_inputs(results: Mapping[str, np.ndarray], names=NAMES) -> dict[str, dict[str, np.ndarray]]:
    """The results each of the figures ``names`` shows, ``{name: {controller: result}}``.

    A figure of one controller gets the MIMO-FSMC's result if there is one, else the SMC's; Fig. 8
    gets both when both are given, and Fig. 11 the SMC's after the MIMO-FSMC's (for its fixed
    lambda and Gamma) if the SMC's has those columns. ValueError (:func:`.data.check_results`,
    :func:`.data.check_columns`) for no result, an unknown controller, a missing column (naming
    it, the controller and the figure) or fewer than two rows.
    """
    results = data.check_results(results)
    main = "fsmc" if "fsmc" in results else "smc"
    smc = results.get("smc") if main == "fsmc" else None
    inputs = {}
    for name in names:
        shown = {main: results[main]}
        if name == "fig08_tracking_errors":
            shown = dict(results)
        elif name == "fig11_lambda_gamma" and smc is not None and all(c in smc.dtype.names for c in REQUIRED[name]):
            shown["smc"] = smc
        for controller, result in shown.items():
            data.check_columns(result, REQUIRED[name], name, controller)
        inputs[name] = shown
    return inputs


def default_workers() -> int:
    """The cores this process may use but one (the caller's), at most :data:`MAX_WORKERS`."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(0, min(cores - 1, MAX_WORKERS))


def _ignore_interrupts() -> None:
    """A worker leaves Ctrl-C (sent to the whole process group) to the process that started it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _warm_up() -> None:
    from .render import warm_up
    warm_up()


def _render(*args) -> Path:
    from .render import render
    return render(*args)


class FigureWriter:
    """Writes the figures into ``out_dir`` (created if missing) as ``PREFIX + name + ".png"``.

    ``workers`` processes draw them (:func:`default_workers` if None; none: this process draws
    them all, as :func:`~orchestration.dualarm.figures.write_figures` does); they are started
    (spawned: nothing of this process's state is copied) and warm up at once. Use it as a context
    manager: leaving it stops the workers (:meth:`close`).
    """

    def __init__(self, out_dir: str | Path, prefix: str = "", *, workers: int | None = None):
        self.out_dir, self.prefix = Path(out_dir), prefix
        workers = default_workers() if workers is None else workers
        self._pool = (ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_ignore_interrupts)
                      if workers > 0 else None)
        self._lock = threading.RLock()  # the executor's thread calls back into _feed
        self._todo: collections.deque[tuple] = collections.deque()  # figures no process has taken
        self._taken: list[tuple[Future, tuple]] = []               # those the workers have
        self._added: set[str] = set()
        self._free = 0  # workers without a figure to draw
        self._closed = False
        self._processes: dict = {}  # the pool's workers (it forgets them when it is shut down)
        try:
            for _ in range(workers):  # the workers start, warm up, then ask for figures
                self._pool.submit(_warm_up).add_done_callback(self._done)
            self._processes = dict(getattr(self._pool, "_processes", None) or {})
        except OSError as exc:  # no process can be started here: this one draws them all
            log.warning("cannot start the figure workers (%s): drawing the figures in this process", exc)
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def start(self, results: Mapping[str, np.ndarray], params: FigureParameters = FigureParameters()) -> None:
        """Have the workers draw the figures that ``results`` already settle: once the
        MIMO-FSMC's result is in, those of :data:`ONE_CONTROLLER` (later results change them
        no more). Nothing is drawn here."""
        if "fsmc" in results:
            self._add(figure_inputs(results, ONE_CONTROLLER), params)

    def finish(self, results: Mapping[str, np.ndarray], params: FigureParameters = FigureParameters()) -> list[Path]:
        """Write the figures of ``results`` (``{"fsmc": result, "smc": result}``, either or
        both; :meth:`start` must have had the same MIMO-FSMC result): those not yet drawn by the
        workers are drawn here, from the back, while the workers draw from the front.

        Returns the files, in figure order. ValueError as :func:`figure_inputs` (all the results
        are checked before this process draws anything).
        """
        self._add(figure_inputs(results), params)
        while True:
            with self._lock:
                job = (self._todo.pop() if self._pool else self._todo.popleft()) if self._todo else None
                handed_out = not self._todo
            if handed_out and self._pool:
                self._pool.shutdown(wait=False)  # nothing left to hand out: the workers exit after theirs
            if job is None:
                break
            _render(*job)
        with self._lock:
            taken = list(self._taken)
        for future, job in taken:
            try:
                future.result()
            except BrokenProcessPool:  # the worker died (killed): draw it here
                _render(*job)
        return [self._path(name) for name in NAMES]

    def close(self) -> None:
        """Stop the workers: no figure is handed out any more, those being drawn are finished;
        workers without one (warming up still, after a first run that failed; done with their
        figures, which would otherwise take a few tenths of a second to tear down their Python)
        stop at once."""
        with self._lock:
            self._closed = True
            self._todo.clear()
            drawing = any(not future.done() for future, _ in self._taken)
        if self._pool is not None:
            idle = [] if drawing else list(self._processes.values())
            self._pool.shutdown(wait=drawing, cancel_futures=True)
            for process in idle:  # the executor has no public way to do it before Python 3.14
                process.terminate()

    def __enter__(self) -> "FigureWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _path(self, name: str) -> Path:
        return self.out_dir / f"{self.prefix}{name}.png"

    def _add(self, inputs: dict[str, dict[str, np.ndarray]], params: FigureParameters) -> None:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        with self._lock:
            for name, shown in inputs.items():
                if name not in self._added:
                    self._added.add(name)
                    self._todo.append((name, shown, self._path(name), params))
        self._feed()

    def _done(self, future: Future) -> None:
        with self._lock:
            self._free += 1
            self._feed()

    def _feed(self) -> None:
        """Give each free worker the figure at the front of the list (called again each time a
        worker finishes one, from the executor's thread)."""
        with self._lock:
            while not self._closed and self._pool is not None and self._free and self._todo:
                try:
                    future = self._pool.submit(_render, *self._todo[0])
                except RuntimeError:  # the pool is broken (BrokenProcessPool) or shut down: finish() draws the rest
                    return
                self._taken.append((future, self._todo.popleft()))
                self._free -= 1
                future.add_done_callback(self._done)
