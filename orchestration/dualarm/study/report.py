"""The summary a study prints: what it varied, runs done and failed, the best and worst points,
the throughput."""
from __future__ import annotations

import re
from typing import Mapping, Sequence

from ..figures.data import LABELS
from .design import Study
from .progress import duration
from .rows import JOINTS, STATUSES, max_error

__all__ = ["format_report", "point", "short"]

_MESSAGE_CHARS = 200
_CAUSE = re.compile(r"\b\w+(?:Error|Exception): [^\n(]*")


def point(row: Mapping, factors: Sequence[str]) -> str:
    """A row's factor values, ``plant.mu=0.3, plant.noise_seed=12``."""
    return ", ".join(f"{k}={row[k]:.6g}" if isinstance(row[k], float) else f"{k}={row[k]}" for k in factors) \
        or "the defaults"


def short(message: str) -> str:
    """A run's message in one line: its first, and the first error the FMUs' log lines below it
    name (``ForceSolveError: implicit interaction-force solve did not converge ...``)."""
    first, _, rest = message.partition("\n")
    cause = _CAUSE.search(rest)
    text = f"{first} ({cause.group(0).strip()})" if cause and cause.group(0) not in first else first
    text = " ".join(text.split())
    return text if len(text) <= _MESSAGE_CHARS else text[:_MESSAGE_CHARS - 3] + "..."


def _joint(row: Mapping) -> int:
    values = [row[f"max_e{i}_deg"] for i in JOINTS]
    return values.index(max(values)) + 1


def _extremes(rows: Sequence[Mapping], controller: str, factors: Sequence[str]) -> list[str]:
    ok = [r for r in rows if r["controller"] == controller and r["status"] == "ok" and max_error(r) is not None]
    if not ok:
        return [f"  {LABELS[controller]:<10} no run ended ok"]
    best, worst = min(ok, key=max_error), max(ok, key=max_error)
    lines = []
    for what, r in (("best", best), ("worst", worst)):
        name = LABELS[controller] if what == "best" else ""
        lines.append(f"  {name:<10} {what:<5}  max |e| {max_error(r):8.4f} deg (joint {_joint(r)})  at "
                     f"{point(r, factors)}")
    return lines


def format_report(rows: Sequence[Mapping], study: Study, *, ran: int, elapsed: float, workers: int,
                  resumed: int) -> str:
    """The summary of ``rows`` (the study's, earlier ones included): ``ran`` of them run now in
    ``elapsed`` seconds on ``workers`` workers, ``resumed`` found in the folder already."""
    factors = study.factors
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    measured = f"; |e| and |u| of t >= {study.errors_from:g} s" if study.errors_from else ""
    lines = [f"study: {study.describe()}; {', '.join(LABELS[c] for c in study.controllers)}; "
             f"stop {study.stop:g} s, step {study.step:g} s{measured}",
             f"  {len(rows)} runs: {counts['ok']} ok, {counts['failed']} failed, {counts['ended-early']} ended early"]
    if ran:
        lines.append(f"  ran {ran} in {duration(elapsed)} on {workers} worker{'s' * (workers != 1)}: "
                     f"{60 * ran / elapsed:.1f} runs/min" + (f"; {resumed} were done already" if resumed else ""))
    else:
        lines.append(f"  nothing to run: the {resumed} runs were done already")
    for controller in study.controllers:
        lines += _extremes(rows, controller, factors)
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        lines.append(f"  not ok ({len(failed)}):")
        for r in failed[:10]:
            lines.append(f"    {r['controller']} at {point(r, factors)}: {r['status']}: {short(r['message'])}")
        if len(failed) > 10:
            lines.append(f"    ... and {len(failed) - 10} more (the table has every message)")
    return "\n".join(lines)
