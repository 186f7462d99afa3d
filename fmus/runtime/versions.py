"""What differs between the FMI 2.0 and the FMI 3.0 build of an adapter FMU, for the adapter base.

One adapter class serves both versions. pythonfmu's export library (FMI 2.0) calls
``get_real``, ``set_integer``, ``setup_experiment``...; pythonfmu3's (FMI 3.0) calls
``get_float64``, ``set_int32``... and never ``setup_experiment``. :class:`FmiVersions`, a base
of :class:`~fmus.runtime.slave.AdapterSlave`, adds the FMI 3.0 names, each the FMI 2.0 call of
the same type (Float64 = Real, Int32 = Integer, Boolean = Boolean), and what FMI 3.0 has
beyond that:

- the ``independent`` variable ``time`` (value reference ``len(table)``), which
  fmi3GetFloat64 answers with the FMU's time, and a setter or a getter of another type refuses
  naming it (FMI 3.0 sets no independent variable);
- the start and stop time, which FMI 3.0 passes to fmi3EnterInitializationMode: pythonfmu3
  drops them, so the FMU's shim (fmus/c/shim/fmi3_shim.c) holds them during that call
  (``fmus_experiment``, :func:`~fmus.runtime.status.experiment_reader`);
- (both versions) pythonfmu and pythonfmu3 put ``resources/`` first on ``sys.path`` at every
  instantiation, only to import the FMU's loader or entry module (which imports the adapter in
  isolation): the instance takes it off again, or ``sys.path`` grows by one entry per instance;
- Int64, UInt64 and String variables, which these FMUs have none of: refused like a wrong
  value reference.

``fmi_version`` is 2 on the class; the entry module of an FMI 3.0 build
(:mod:`fmus.packaging.builder`) subclasses :meth:`FmiVersions.fmi3_class`: the adapter with
``fmi_version = 3`` and a ``do_step`` whose result has the ``status`` and
``terminateSimulation`` that pythonfmu3 looks up on it (on a plain bool both lookups fail, each
raising and clearing an AttributeError in every step). The messages name
the calls of the version (:data:`CALLS`), and the log messages carry the ``debug`` attribute
that pythonfmu3 reads (pythonfmu's own message object has none).
"""
from __future__ import annotations

import math
import os
import sys
from typing import ClassVar

from .status import experiment_reader
from .variables import BOOLEAN, INTEGER, REAL

__all__ = ["CALLS", "FmiVersions", "LogMessage"]

#: (version, "get" or "set", type) -> the FMI function's name without its prefix, for messages.
CALLS = {
    **{(2, "get", t): f"get{n}" for t, n in ((REAL, "Real"), (INTEGER, "Integer"), (BOOLEAN, "Boolean"))},
    **{(2, "set", t): f"set{n}" for t, n in ((REAL, "Real"), (INTEGER, "Integer"), (BOOLEAN, "Boolean"))},
    **{(3, "get", t): f"get{n}" for t, n in ((REAL, "Float64"), (INTEGER, "Int32"), (BOOLEAN, "Boolean"))},
    **{(3, "set", t): f"set{n}" for t, n in ((REAL, "Float64"), (INTEGER, "Int32"), (BOOLEAN, "Boolean"))},
}


class LogMessage:
    """A log message as both export libraries read it (status, category, msg, debug)."""

    __slots__ = ("status", "category", "msg", "debug")

    def __init__(self, status: int, category: str, msg: str):
        self.status, self.category, self.msg, self.debug = status, category, msg, False


class _StepResult:
    """What pythonfmu3 reads of ``do_step``'s result (a discard: the shim makes it an error if
    the slave reported one)."""

    __slots__ = ("status", "terminateSimulation")

    def __init__(self, status: int):
        self.status, self.terminateSimulation = status, False


#: do_step's bool -> its FMI 3.0 result (fmi3OK, fmi3Discard).
_STEP_RESULTS = {True: _StepResult(0), False: _StepResult(2)}


class FmiVersions:
    """The FMI 3.0 entry points of the adapter base (see the module docstring)."""

    #: The FMI version of the build: 2, or 3 in the subclass an FMI 3.0 FMU instantiates.
    fmi_version: ClassVar[int] = 2

    @classmethod
    def fmi3_class(cls) -> type:
        """This adapter as an FMI 3.0 build instantiates it (see the module docstring)."""
        fmi2_step = cls.do_step

        def do_step(self, current_time: float, step_size: float) -> _StepResult:
            return _STEP_RESULTS[fmi2_step(self, current_time, step_size)]

        return type(cls.__name__, (cls,), {"fmi_version": 3, "do_step": do_step, "__module__": cls.__module__})

    def call_name(self, kind: str, type_: str) -> str:
        """The name of the ``kind`` ("get"/"set") call of ``type_`` in this FMU's version."""
        return CALLS[self.fmi_version, kind, type_]

    def log(self, msg: str, status=0, category: str | None = None, debug=None) -> None:
        """Queue a log message for the export library (both versions read this object)."""
        status = int(status)
        if category is None:
            category = f"logStatus{('Ok', 'Warning', 'Discard', 'Error', 'Fatal', 'Pending')[status]}"
            if category not in self.log_categories:
                category = "logAll"
        self.log_queue.append(LogMessage(status, category, msg))

    def experiment_from_host(self) -> None:
        """FMI 3.0: take the start and stop time of the fmi3EnterInitializationMode in progress."""
        read = experiment_reader(self.resources, self.model_identifier)
        experiment = read() if read is not None else None
        if experiment is None:
            return
        if not math.isfinite(experiment[0]):   # else setup_experiment names FMI 2.0's call
            self._fail(3, f"enterInitializationMode: startTime = {experiment[0]!r} is not finite")
            return
        self.setup_experiment(*experiment)

    def forget_resources_on_path(self) -> None:
        """Take the FMU's ``resources/`` off ``sys.path`` (see the module docstring)."""
        if self.resources:
            here = os.path.abspath(self.resources)
            sys.path[:] = [entry for entry in sys.path
                           if not (isinstance(entry, str) and entry and os.path.abspath(entry) == here)]

    # FMI 3.0 names ---------------------------------------------------------------------------

    def get_float64(self, vrs: list[int]) -> list[float]:
        time_vr = len(self.table)
        if time_vr not in vrs:
            return self.get_real(vrs)
        others = [vr for vr in vrs if vr != time_vr]
        values = iter(self.get_real(others))
        return [self.time if vr == time_vr else next(values) for vr in vrs]

    def set_float64(self, vrs: list[int], values: list[float]) -> None:
        if not self._time_in("setFloat64", vrs, "it cannot be set (FMI 3.0 sets no independent variable)"):
            self.set_real(vrs, values)

    def get_int32(self, vrs: list[int]) -> list[int]:
        if self._time_in("getInt32", vrs, "it is Float64, not Int32"):
            return [0] * len(vrs)
        return self.get_integer(vrs)

    def set_int32(self, vrs: list[int], values: list[int]) -> None:
        if not self._time_in("setInt32", vrs, "it is Float64, not Int32"):
            self.set_integer(vrs, values)

    def _time_in(self, call: str, vrs: list[int], why: str) -> bool:
        """True (and the call refused) if ``vrs`` has the value reference of ``time``, which the
        table does not know (it would say that the reference does not exist)."""
        time_vr = len(self.table)
        if time_vr not in vrs:
            return False
        self._fail(3, f"{call} at t={self.time!r}: value reference {time_vr} is time, the independent "
                      f"variable: {why}")
        return True

    def _no_such_type(self, call: str, type_name: str, vrs: list[int]) -> None:
        if vrs:
            self._fail(3, f"{call}: value references {list(vrs)} at t={self.time!r}: this FMU has "
                          f"no {type_name} variables")

    def get_int64(self, vrs: list[int]) -> list[int]:
        self._no_such_type("getInt64", "Int64", vrs)
        return [0] * len(vrs)

    def set_int64(self, vrs: list[int], values: list[int]) -> None:
        self._no_such_type("setInt64", "Int64", vrs)

    def get_uint64(self, vrs: list[int]) -> list[int]:
        self._no_such_type("getUInt64", "UInt64", vrs)
        return [0] * len(vrs)

    def set_uint64(self, vrs: list[int], values: list[int]) -> None:
        self._no_such_type("setUInt64", "UInt64", vrs)
