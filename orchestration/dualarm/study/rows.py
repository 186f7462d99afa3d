"""What a row of the study's table holds: one run, its factor values, its status, its metrics.

Columns, in order: ``run_id``, ``sample``, ``controller``, one column per factor (named by its
key, ``plant.mu``), ``status`` (:data:`STATUSES`) and ``message`` (empty when ok), the metrics
(:data:`METRICS`: max and RMS |e| per joint in degrees, the final F1 + F2 and m g / mu in N,
max |u| per joint in N m, the time the run reached), ``stop``, ``step``, ``errors_from`` (the
errors and torques are those of t >= errors_from), ``wall_time_s`` and ``worker``. A metric
the run did not give (no row computed, the load not held at the end) is None. Plain Python: a
worker builds rows without the table's file formats.
"""
from __future__ import annotations

from typing import Mapping

from .design import Run

__all__ = ["STATUSES", "JOINTS", "METRICS", "HEAD", "TAIL", "row", "max_error", "columns"]

STATUSES = ("ok", "failed", "ended-early")
JOINTS = range(1, 5)
METRICS = ([f"max_e{i}_deg" for i in JOINTS] + [f"rms_e{i}_deg" for i in JOINTS]
           + ["F1_plus_F2_N", "m_g_over_mu_N"] + [f"max_u{i}_Nm" for i in JOINTS] + ["end_time"])
#: The columns before the factors and after them, with their types.
HEAD = {"run_id": "string", "sample": "int64", "controller": "string"}
TAIL = {"status": "string", "message": "string", **{m: "float64" for m in METRICS},
        "stop": "float64", "step": "float64", "errors_from": "float64", "wall_time_s": "float64", "worker": "string"}


def row(run: Run, status: str, message: str = "", metrics: Mapping[str, float | None] | None = None,
        wall_time: float | None = None, worker: str = "") -> dict:
    """A run's row; ``metrics`` holds some of :data:`METRICS` (the others are None)."""
    if status not in STATUSES:
        raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
    metrics = metrics or {}
    unknown = set(metrics) - set(METRICS)
    if unknown:
        raise ValueError(f"unknown metrics {sorted(unknown)}")
    return {"run_id": run.run_id, "sample": run.sample, "controller": run.controller, **dict(run.values),
            "status": status, "message": message, **{m: metrics.get(m) for m in METRICS},
            "stop": run.stop, "step": run.step, "errors_from": run.errors_from, "wall_time_s": wall_time,
            "worker": worker}


def max_error(row: Mapping) -> float | None:
    """The largest of a row's max |e| over the four joints [deg] (None if it has none)."""
    values = [row[f"max_e{i}_deg"] for i in JOINTS]
    return None if any(v is None for v in values) else max(values)


def columns(factors) -> list[str]:
    """The column names of a study of these factors (keys)."""
    return [*HEAD, *factors, *TAIL]
