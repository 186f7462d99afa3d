"""What an adapter FMU's fmi2GetFMUstate hands to the master: its complete state."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .clock import Clock

__all__ = ["Snapshot"]


@dataclass(frozen=True)
class Snapshot:
    """A complete FMU state of an :class:`~fmus.runtime.slave.AdapterSlave`: the variable values,
    the clock, the phase flags and a deep copy of the library's own state (``model``)."""

    model_identifier: str
    clock: Clock
    start_time: float
    values: tuple[bytes, bytes]   # ValueStore.snapshot()
    dirty: bool
    needs_setup: bool
    model_ready: bool
    error: str | None
    model: Any
