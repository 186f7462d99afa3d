"""When a factor can first change a run: a study whose runs all stop before then varies nothing.

The plant holds no load before the grip, so the load's parameters (mu, g, its masses) cannot
act before it, and the final load mass not before the load change either; the trajectory's
transport arc starts at the grip. The times are the runs' parameters, not numbers of this
module: the grip at ``trajectory.t_grasp``, the load change at ``plant.load_mass_change_time``,
as :func:`~orchestration.dualarm.settings.run_parameters` gives them (the FMUs' start values
with the study's settings), or the earliest value of the factor when the study varies them.
"""
from __future__ import annotations

from ..settings import run_parameters
from .design import Study

__all__ = ["EVENTS", "WAITING", "idle_warning"]

#: The events a factor may wait for, and the parameter that holds the time of each.
EVENTS = {"the grip": "trajectory.t_grasp", "the load change": "plant.load_mass_change_time"}
#: The parameters that cannot act before these events (all of them).
WAITING = {**{f"plant.{name}": ("the grip",) for name in ("mu", "g", "load_mass_initial")},
           "plant.load_mass_final": ("the grip", "the load change"),
           **{f"trajectory.{name}": ("the grip",)
              for name in ("circle_x", "circle_y", "circle_r", "psi_start", "psi_final", "d1")}}


def _earliest(study: Study, key: str) -> float | None:
    """The earliest value of the parameter ``key`` in the study's runs (None if it is drawn)."""
    if key in {d.key for d in study.draws}:
        return None
    for grid in study.grid:
        if grid.key == key:
            return float(min(grid.values))
    instance, _, name = key.partition(".")
    try:
        parameters = run_parameters(study.settings, study.controllers[0])
    except ValueError:   # a setting the library refuses: the runs will say so in their rows
        return None
    return float(getattr(getattr(parameters, instance), name))


def idle_warning(study: Study) -> str | None:
    """A line that names the factors no run of ``study`` reaches the time of (None if there is
    none): they cannot act before the stop, and the runs do not differ in them."""
    times = {event: _earliest(study, key) for event, key in EVENTS.items()}
    idle = []
    for factor in study.factors:
        events = WAITING.get(factor, ())
        if not events or any(times[event] is None for event in events):
            continue
        event = max(events, key=lambda e: times[e])
        if study.stop < times[event]:
            idle.append(f"{factor} (from {event}, t = {times[event]:g} s: {EVENTS[event]})")
    if not idle:
        return None
    return (f"every run stops at {study.stop:g} s, before {' and '.join(idle)} can act: the runs do not differ "
            f"in {'it' if len(idle) == 1 else 'them'}")
