"""The FMI getters and setters of an adapter FMU (:class:`~fmus.runtime.slave.AdapterSlave`), one
path for every type: what the shim does not answer itself comes here.

A getter brings stale outputs up to date first and answers from the value store; a setter stores
free inputs with plain values at once, and checks everything else (a wrong value reference, an
output, a fixed parameter once initialized, a value its variable rejects), then applies all of
the values or none; tunable parameters set between steps go to the adapter's
``parameters_changed``. A problem is logged and reported as fmi2Error, never raised.
"""
from __future__ import annotations

from typing import Any

from pythonfmu.enums import Fmi2Status

from .phases import INITIALIZED, TERMINATED
from .store import SETTABLE
from .table import all_finite
from .variables import BOOLEAN, INTEGER, PARAMETER, REAL

__all__ = ["VariableAccess"]

_ERROR = Fmi2Status.error.value
_DEFAULT = {REAL: 0.0, INTEGER: 0, BOOLEAN: False}


class VariableAccess:
    """The getters and setters of :class:`~fmus.runtime.slave.AdapterSlave` (a base of it: they
    use its table, values, phase, time, refresh and error reporting)."""

    # One path for every type: get_real, get_integer and get_boolean are made by _getter from one
    # body, the setters by _setter (no extra call on the hot path).

    def _getter(type_: str):
        def get(self, vrs: list[int]) -> list:
            """The values of ``vrs``, brought up to date first."""
            if self._dirty:
                self._refresh()
            if self.table.of_type[type_].issuperset(vrs):
                store = self.values.reals if type_ == REAL else self.values.ints
                return [bool(store[vr]) for vr in vrs] if type_ == BOOLEAN else [store[vr] for vr in vrs]
            return self._bad_get(vrs, type_)

        get.__name__ = f"get_{type_.lower()}"
        get.__qualname__ = f"VariableAccess.{get.__name__}"
        return get

    def _setter(type_: str):
        def set_(self, vrs: list[int], values: list) -> None:
            """Set inputs and parameters: the fast path for unbounded inputs with plain values,
            else every value checked, then all of them applied or none."""
            if (self.values.control[SETTABLE] and self.table.free_inputs[type_].issuperset(vrs)
                    and (type_ != REAL or all_finite(values))):
                store = self.values.reals if type_ == REAL else self.values.ints
                if type_ == BOOLEAN:
                    values = [bool(x) for x in values]
                for vr, x in zip(vrs, values):
                    store[vr] = x
                if not self._dirty and not self.table.feedthrough.isdisjoint(vrs):
                    self._dirty = True
                return
            self._set_checked(vrs, values, type_)

        set_.__name__ = f"set_{type_.lower()}"
        set_.__qualname__ = f"VariableAccess.{set_.__name__}"
        return set_

    get_real, get_integer, get_boolean = _getter(REAL), _getter(INTEGER), _getter(BOOLEAN)
    set_real, set_integer, set_boolean = _setter(REAL), _setter(INTEGER), _setter(BOOLEAN)
    del _getter, _setter

    def get_string(self, vrs: list[int]) -> list[str]:
        self._no_such_type("getString", "String", vrs)
        return [""] * len(vrs)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._no_such_type("setString", "String", vrs)

    def _bad_get(self, vrs: list[int], type_: str) -> list:
        """The answer to a get with a wrong value reference: an error, and a list of the right length."""
        of_type = self.table.of_type[type_]
        try:
            self._fail(_ERROR, f"{self.call_name('get', type_)} at t={self._time!r}: " + "; ".join(
                self.table.describe_wrong_ref(vr, type_) for vr in vrs if vr not in of_type))
        except Exception as exc:
            self._fail_hook(_ERROR, self.call_name("get", type_), exc)
        values = self.values
        return [values[vr] if vr in of_type else _DEFAULT[type_] for vr in vrs]

    def _set_checked(self, vrs: list[int], values: list, type_: str) -> None:
        """The general setter: validate every value, then apply all of them or none."""
        call = self.call_name("set", type_)
        if self._phase == TERMINATED:
            names = ", ".join(self.table[vr].name if 0 <= vr < len(self.table) else f"#{vr}" for vr in vrs)
            v = self.fmi_version
            self._fail(_ERROR, f"{call} of {names} after fmi{v}Terminate: FMI {v}.0 allows no set in "
                               f"the Terminated state (fmi{v}Reset first)")
            return
        try:
            problems, changes = self.table.check_values(vrs, values, type_,
                                                        initialized=self._phase in INITIALIZED)
            for problem in problems:
                self._fail(_ERROR, f"{call} at t={self._time!r}: {problem}")
            if not problems:
                self._apply(call, changes)
        except Exception as exc:
            self._fail_hook(_ERROR, call, exc)

    def _apply(self, call: str, changes: list[tuple[int, Any]]) -> None:
        store = self.values
        tunable_changed = []
        old = []
        for vr, x in changes:
            v = self.table[vr]
            old.append((vr, store[vr]))
            store[vr] = x
            if v.causality == PARAMETER:
                if self._phase not in INITIALIZED:
                    self._needs_setup = True
                    self._dirty = True
                else:
                    tunable_changed.append(v.name)
            elif vr in self.table.feedthrough:
                self._dirty = True
        if tunable_changed:
            names = tuple(dict.fromkeys(tunable_changed))
            try:
                self.parameters_changed(names)
            except Exception as exc:
                for vr, x in reversed(old):
                    store[vr] = x
                self._fail_hook(_ERROR, f"{call}: parameters_changed({', '.join(names)})", exc)
                return
            self._dirty = True
