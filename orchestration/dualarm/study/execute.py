"""One run of a study as a worker runs it: the closed loop, one Execution, its row.

Nothing here knows of Dask: :func:`execute` is what ``dualarm simulate`` does for one
controller (the same :func:`~orchestration.dualarm.closed_loop.closed_loop`, the same
Gauss-Seidel Execution, the same :func:`~orchestration.dualarm.summary.summarize`), recording only
the columns the metrics need. A failure of the run (an FMU's error or discard, a start value the
FMU refuses, a variable the closed loop does not have) is the row's status and message, never an
exception.

A worker keeps its loaded closed loop between runs (:class:`KeptLoop`): the next run of the same
FMUs, step and stop resets it (:meth:`~orchestration.master.Execution.reset`: fmi2Reset/fmi3Reset,
the run's start values) rather than loading, instantiating and freeing the FMUs again, and gives
the numbers of a fresh loop bit for bit. A loop whose run did not end ok is closed and thrown
away: the next run builds one anew.
"""
from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np

from orchestration.master import Execution, TimeSeriesRecorder
from plant.parameters import PlantParameters

from ..closed_loop import closed_loop, plant_parameters
from ..summary import summarize
from .design import Run
from .rows import JOINTS, row

__all__ = ["RECORDED", "KeptLoop", "kept_loop", "execute", "metrics"]

#: The variables a study records: what :func:`metrics` reads.
RECORDED = ([f"controller.e[{i}]" for i in JOINTS] + [f"controller.u[{i}]" for i in JOINTS]
            + ["plant.F[1]", "plant.F[3]", "plant.load_mass", "trajectory.grip"])


def metrics(result: np.ndarray, plant: PlantParameters | None, errors_from: float = 0.0) -> dict:
    """The row's metrics of a run's result: |e| and |u| over t >= ``errors_from`` up to where the
    run ended, the force balance at its end (none without a row)."""
    if plant is None or not result.size:
        return {}
    out = {"end_time": float(result["time"][-1])}
    if errors_from > result["time"][0]:
        result = result[result["time"] >= errors_from]
    if not result.size:   # ended before errors_from
        return out
    s = summarize(result, plant)
    for i in JOINTS:
        out[f"max_e{i}_deg"] = s["max_error_deg"][i - 1]
        out[f"rms_e{i}_deg"] = s["rms_error_deg"][i - 1]
        out[f"max_u{i}_Nm"] = float(np.max(np.abs(result[f"controller.u[{i}]"])))
    out["F1_plus_F2_N"] = s["final_grip_force"]
    out["m_g_over_mu_N"] = s["final_weight_over_mu"]
    return out


class KeptLoop:
    """The closed loop a process keeps between runs: one Execution (and its recorder) of one set
    of FMUs, step and stop; :meth:`take` gives it for a run, reset, or a new one."""

    def __init__(self):
        self.key: tuple | None = None
        self.execution: Execution | None = None
        self.recorder: TimeSeriesRecorder | None = None

    def take(self, key: tuple, system, run: Run) -> tuple[Execution, TimeSeriesRecorder]:
        """The loop of ``key`` reset to ``system``'s start values, else a new one of ``system``."""
        if self.key == key and self.execution is not None and not self.execution.closed:
            try:
                self.execution.reset(system.start_values)
                return self.execution, self.recorder
            except BaseException:
                self.discard()
                raise
        self.discard()
        recorder = TimeSeriesRecorder(RECORDED)
        execution = Execution(system, 0.0, run.step, "ordered", [recorder], stop=run.stop)
        self.key, self.execution, self.recorder = key, execution, recorder
        return execution, recorder

    def discard(self) -> None:
        """Close the loop kept, if any: the next run builds one anew."""
        execution, self.key, self.execution, self.recorder = self.execution, None, None, None
        if execution is not None:
            execution.close()


_threads = threading.local()


def kept_loop() -> KeptLoop:
    """This thread's kept loop (a worker of several threads runs a run on each)."""
    kept = getattr(_threads, "loop", None)
    if kept is None:
        kept = _threads.loop = KeptLoop()
    return kept


def execute(run: Run, fmu_dir: str | Path, worker: str = "", fmi: int = 2, runtime: str = "python") -> dict:
    """Co-simulate ``run`` with the FMUs in ``fmu_dir`` (of FMI ``fmi`` and ``runtime``, see
    :func:`~orchestration.dualarm.closed_loop.fmu_paths`); its row (:func:`.row`).

    The wall time covers describing the system, setting the FMUs up (loading them, or resetting
    the kept loop: :class:`KeptLoop`), initializing and stepping them.
    """
    started = time.perf_counter()
    plant = recorder = None
    status, message = "ok", ""
    try:
        system = closed_loop(fmu_dir, run.controller, run.all_settings(), fmi=fmi, runtime=runtime)
        plant = plant_parameters(system)
        key = (str(fmu_dir), repr(fmi), repr(runtime), run.step, run.stop)
        execution, recorder = kept_loop().take(key, system, run)
        try:
            execution.run(run.stop)
        finally:
            if execution.closed or execution.ended_by is not None:  # it failed (a failed run closes it) or ended
                kept_loop().discard()
        if execution.ended_by is not None:
            status = "ended-early"
            message = (f"the simulation was ended by instance {execution.ended_by!r} at t = {execution.time:g} s "
                       f"of {run.stop:g} s")
    except Exception as exc:  # the run's failure is its row
        status, message = "failed", f"{type(exc).__name__}: {exc}"
    wall = time.perf_counter() - started
    result = recorder.result() if recorder is not None and len(recorder) else np.empty(0)
    return row(run, status, message, metrics(result, plant, run.errors_from), wall, worker)
