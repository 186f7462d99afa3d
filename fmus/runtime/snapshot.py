"""What an adapter FMU's fmi2GetFMUstate hands to the master: its complete state, how it is
taken from the slave and put back."""

from __future__ import annotations

import copy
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

    @classmethod
    def of(cls, slave) -> "Snapshot":
        """The state of ``slave`` now (the library's state deep-copied)."""
        model = copy.deepcopy(slave.get_model_state()) if slave._model_ready else None
        return cls(model_identifier=slave.model_identifier, clock=slave._clock, start_time=slave.start_time,
                   values=slave.values.snapshot(), dirty=slave._dirty, needs_setup=slave._needs_setup,
                   model_ready=slave._model_ready, error=slave._error, model=model)

    def restore(self, slave) -> None:
        """Put this state back into ``slave`` (its values in place, so the shim keeps their
        addresses). The library objects are rebuilt from the restored parameter values (a
        parameter may have changed since the state was taken), then given their state."""
        slave.values.restore(self.values)
        slave._clock, slave._time = self.clock, self.clock.time
        slave.start_time = self.start_time
        slave._dirty, slave._needs_setup = self.dirty, self.needs_setup
        slave._model_ready, slave._error = self.model_ready, self.error
        if self.model_ready:
            slave.setup_model()
            slave.set_model_state(copy.deepcopy(self.model))
